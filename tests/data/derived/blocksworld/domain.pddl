; Blocksworld with derived predicates, written for nsplan's tests: `clear`, `handempty`
; and the transitive `above` are not set by actions but follow from `on` and `holding`.
(define (domain blocksworld-derived)
  (:requirements :strips :typing :negative-preconditions :derived-predicates
                 :disjunctive-preconditions :existential-preconditions)
  (:types block)
  (:predicates (on ?x - block ?y - block)
               (ontable ?x - block)
               (holding ?x - block)
               (clear ?x - block)
               (handempty)
               (above ?x - block ?y - block))

  (:derived (clear ?x - block)
    (and (not (holding ?x))
         (not (exists (?y - block) (on ?y ?x)))))

  (:derived (handempty)
    (not (exists (?x - block) (holding ?x))))

  ; recursive: x is above y if it is on y or on something above y
  (:derived (above ?x ?y)
    (or (on ?x ?y)
        (exists (?z - block) (and (on ?x ?z) (above ?z ?y)))))

  (:action pick-up
    :parameters (?x - block)
    :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (not (ontable ?x)) (holding ?x)))

  (:action put-down
    :parameters (?x - block)
    :precondition (holding ?x)
    :effect (and (not (holding ?x)) (ontable ?x)))

  (:action stack
    :parameters (?x - block ?y - block)
    :precondition (and (holding ?x) (clear ?y))
    :effect (and (not (holding ?x)) (on ?x ?y)))

  (:action unstack
    :parameters (?x - block ?y - block)
    :precondition (and (on ?x ?y) (clear ?x) (handempty))
    :effect (and (holding ?x) (not (on ?x ?y)))))
