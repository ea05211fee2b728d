; Conditional and universal effects: moving the briefcase moves everything in it.
(define (domain briefcase)
  (:requirements :strips :typing :conditional-effects :negative-preconditions)
  (:types place item)
  (:predicates (at-case ?p - place) (at ?i - item ?p - place) (in ?i - item))
  (:action move
    :parameters (?from - place ?to - place)
    :precondition (at-case ?from)
    :effect (and (not (at-case ?from)) (at-case ?to)
                 (forall (?i - item)
                   (when (in ?i) (and (at ?i ?to) (not (at ?i ?from)))))))
  (:action put-in
    :parameters (?i - item ?p - place)
    :precondition (and (at ?i ?p) (at-case ?p) (not (in ?i)))
    :effect (in ?i))
  (:action take-out
    :parameters (?i - item)
    :precondition (in ?i)
    :effect (not (in ?i))))
