; 6 blocks in two towers, reversed into one tower.
(define (problem blocks-6-1)
  (:domain blocks)
  (:objects a b c d e f)
  (:init (handempty) (ontable a) (on b a) (on c b) (clear c)
         (ontable d) (on e d) (on f e) (clear f))
  (:goal (and (on a b) (on b c) (on c d) (on d e) (on e f))))
