; VAL's type leniencies: `object` listed in :types, `?x - object`, a type with two parents
(define (domain types)
  (:requirements :typing)
  (:types object place thing - object crate - thing crate - place)
  (:predicates (on ?c - thing ?p - object) (free ?p - place) (any ?x - object))
  (:action stack :parameters (?c - crate ?d - crate ?x - object)
    :precondition (and (free ?d) (any ?x) (on ?c ?x))
    :effect (and (on ?c ?d) (not (free ?d)) (not (on ?c ?x)))))
