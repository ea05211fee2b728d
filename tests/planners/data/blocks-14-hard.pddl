; 14 blocks: far too hard for blind A* within a second or two (used for timeout tests).
(define (problem bw-14-1) (:domain blocks) (:objects b0 b1 b2 b3 b4 b5 b6 b7 b8 b9 b10 b11 b12 b13)
 (:init (ontable b13) (on b10 b13) (on b0 b10) (on b12 b0) (on b5 b12) (on b8 b5) (on b7 b8) (clear b7) (ontable b6) (on b4 b6) (clear b4) (ontable b3) (clear b3) (ontable b11) (on b2 b11) (clear b2) (ontable b1) (clear b1) (ontable b9) (clear b9) (handempty))
 (:goal (and (on b1 b6) (on b11 b1) (on b7 b11) (on b12 b4) (on b2 b12) (on b13 b2) (on b3 b13) (on b0 b10) (on b8 b0) (on b5 b9))))

