(define (problem dup-1) (:domain dup)
  (:init)
  (:goal (p)))
