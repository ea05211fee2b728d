; Action costs: the direct road is one step but costs 10, the detour two steps of cost 1.
(define (domain roads)
  (:requirements :strips :typing :action-costs)
  (:types place)
  (:predicates (at ?p - place) (road ?a - place ?b - place) (toll ?a - place ?b - place))
  (:functions (total-cost) - number)
  (:action drive
    :parameters (?a - place ?b - place)
    :precondition (and (at ?a) (road ?a ?b))
    :effect (and (not (at ?a)) (at ?b) (increase (total-cost) 1)))
  (:action drive-toll
    :parameters (?a - place ?b - place)
    :precondition (and (at ?a) (toll ?a ?b))
    :effect (and (not (at ?a)) (at ?b) (increase (total-cost) 10))))
