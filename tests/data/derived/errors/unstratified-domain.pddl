; Not stratifiable: `winning` depends negatively on `losing` and `losing` on `winning`.
(define (domain unstratified)
  (:requirements :strips :negative-preconditions :derived-predicates)
  (:predicates (move ?x ?y) (winning ?x) (losing ?x) (done))
  (:derived (winning ?x) (and (move ?x ?x) (not (losing ?x))))
  (:derived (losing ?x) (not (winning ?x)))
  (:action finish :parameters (?x) :precondition (winning ?x) :effect (done)))
