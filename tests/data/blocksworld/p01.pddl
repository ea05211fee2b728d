; 4 blocks: C on A, A and B and D on the table; build D-C-B-A.
(define (problem blocks-4-0)
  (:domain blocks)
  (:objects d b a c)
  (:init (clear c) (clear b) (clear d) (ontable a) (ontable b) (ontable d) (on c a) (handempty))
  (:goal (and (on d c) (on c b) (on b a))))
