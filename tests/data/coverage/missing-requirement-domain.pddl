; uses (= ...) and (not ...) without declaring :equality or :negative-preconditions
(define (domain forgetful)
  (:requirements :strips)
  (:predicates (at ?x) (visited ?x))
  (:action go :parameters (?a ?b)
    :precondition (and (at ?a) (not (= ?a ?b)) (not (visited ?b)))
    :effect (and (not (at ?a)) (at ?b) (visited ?b))))
