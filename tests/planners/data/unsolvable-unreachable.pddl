; Unsolvable, and visibly so in the delete relaxation: no block is clear, so nothing can
; ever be picked up or unstacked, and (holding a) is unreachable. The translator proves it.
(define (problem blocks-stuck)
  (:domain blocks)
  (:objects a b)
  (:init (ontable a) (on b a) (handempty))
  (:goal (and (holding a))))
