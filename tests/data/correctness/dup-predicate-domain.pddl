(define (domain dup)
  (:requirements :strips)
  (:predicates (p) (q) (p ?x))
  (:action a :parameters () :precondition (and) :effect (p)))
