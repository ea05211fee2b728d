(define (problem when-eq-1) (:domain when-eq)
  (:objects a b - spot)
  (:init (home b))
  (:goal (and (marked a) (home a) (marked b) (not (home b)))))
