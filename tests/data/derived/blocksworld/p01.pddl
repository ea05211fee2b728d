; c on a; b and d on the table. Goal: a tower with a above d and d above c (derived),
; b on the table.
(define (problem bw-derived-p01)
  (:domain blocksworld-derived)
  (:objects a b c d - block)
  (:init (on c a) (ontable a) (ontable b) (ontable d))
  (:goal (and (above a c) (above d c) (on a d) (ontable b))))
