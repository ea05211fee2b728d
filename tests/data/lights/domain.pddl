; Negative preconditions and equality: a robot walks between rooms and toggles lights.
(define (domain lights)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types room)
  (:predicates (at ?r - room) (lit ?r - room) (connected ?a - room ?b - room) (broken ?r - room))
  (:action walk
    :parameters (?from - room ?to - room)
    :precondition (and (at ?from) (connected ?from ?to) (not (= ?from ?to)))
    :effect (and (not (at ?from)) (at ?to)))
  (:action switch-on
    :parameters (?r - room)
    :precondition (and (at ?r) (not (lit ?r)) (not (broken ?r)))
    :effect (lit ?r))
  (:action switch-off
    :parameters (?r - room)
    :precondition (and (at ?r) (lit ?r))
    :effect (not (lit ?r))))
