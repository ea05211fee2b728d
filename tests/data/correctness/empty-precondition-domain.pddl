(define (domain dup)
  (:requirements :strips)
  (:predicates (p) (q))
  (:action a :parameters () :precondition () :effect (p)))
