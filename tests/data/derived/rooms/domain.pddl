; Rooms joined by doors, written for nsplan's tests of derived predicates: `reachable` is
; recursive, `isolated` negates it (a higher stratum), `danger` mixes a derived and a
; negated basic atom, and `safe` is universally quantified over `isolated`. `survey` has a
; negated derived precondition and a conditional effect whose condition is derived.
(define (domain rooms)
  (:requirements :strips :typing :negative-preconditions :derived-predicates
                 :conditional-effects :universal-preconditions
                 :existential-preconditions :disjunctive-preconditions)
  (:types room)
  (:predicates (robot-at ?r - room)
               (link ?a - room ?b - room)
               (open ?a - room ?b - room)
               (lit ?r - room)
               (surveyed ?r - room)
               (reachable ?r - room)
               (isolated ?r - room)
               (danger)
               (safe))

  (:derived (reachable ?r - room)
    (or (robot-at ?r)
        (exists (?s - room) (and (reachable ?s) (link ?s ?r) (open ?s ?r)))))

  (:derived (isolated ?r - room) (not (reachable ?r)))

  (:derived (danger) (exists (?r - room) (and (reachable ?r) (not (lit ?r)))))

  (:derived (safe) (forall (?r - room) (or (lit ?r) (isolated ?r))))

  (:action move
    :parameters (?a - room ?b - room)
    :precondition (and (robot-at ?a) (link ?a ?b) (open ?a ?b))
    :effect (and (not (robot-at ?a)) (robot-at ?b)))

  (:action open-door
    :parameters (?a - room ?b - room)
    :precondition (and (robot-at ?a) (link ?a ?b) (not (open ?a ?b)))
    :effect (and (open ?a ?b) (open ?b ?a)))

  (:action close-door
    :parameters (?a - room ?b - room)
    :precondition (and (robot-at ?a) (open ?a ?b))
    :effect (and (not (open ?a ?b)) (not (open ?b ?a))))

  (:action switch-on
    :parameters (?r - room)
    :precondition (and (robot-at ?r) (not (lit ?r)))
    :effect (lit ?r))

  (:action survey
    :parameters ()
    :precondition (not (danger))
    :effect (forall (?r - room) (when (reachable ?r) (surveyed ?r)))))
