(define (domain dup)
  (:requirements :strips)
  (:predicates (p) (have ?x))
  (:action a :parameters () :precondition (have wrench) :effect (p)))
