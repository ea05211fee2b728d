; Unsolvable but relaxed-solvable: a on b and b on a at once. The translator cannot see
; it, so a complete search must exhaust the 13 reachable states to prove it.
(define (problem blocks-cycle)
  (:domain blocks)
  (:objects a b)
  (:init (clear a) (clear b) (ontable a) (ontable b) (handempty))
  (:goal (and (on a b) (on b a))))
