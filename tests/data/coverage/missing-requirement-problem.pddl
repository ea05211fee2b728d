(define (problem forgetful-1) (:domain forgetful)
  (:objects p q r)
  (:init (at p) (visited p))
  (:goal (and (visited q) (visited r))))
