;; Blocksworld-new: one robot arm restacks blocks on a table with named positions.
;;
;; Unlike the IPC 4-operator blocksworld there is no position-free (ontable ?x):
;; the table has named positions (the stack positions t1..tk where the initial
;; stacks stand, plus six interim positions p1..p6), so every put-down and every
;; pick-up says where the block is. A position holds at most one block directly;
;; (clear-table ?p) says that position is free.

(define (domain blocksworld-new)
  (:requirements :strips :typing)
  (:types block position)
  (:predicates
    (on ?b1 - block ?b2 - block)       ; block ?b1 stands directly on block ?b2
    (on-table ?b - block ?p - position) ; block ?b stands on the table at position ?p
    (clear ?b - block)                 ; nothing is on block ?b and it is not held
    (clear-table ?p - position)        ; no block stands at position ?p
    (hand-empty)                       ; the arm holds nothing
    (holding ?b - block))              ; the arm holds block ?b

  (:action pick-up
    :parameters (?b - block ?p - position)
    :precondition (and (clear ?b) (on-table ?b ?p) (hand-empty))
    :effect (and (holding ?b) (clear-table ?p)
                 (not (on-table ?b ?p)) (not (clear ?b)) (not (hand-empty))))

  (:action put-down
    :parameters (?b - block ?p - position)
    :precondition (and (holding ?b) (clear-table ?p))
    :effect (and (on-table ?b ?p) (clear ?b) (hand-empty)
                 (not (holding ?b)) (not (clear-table ?p))))

  (:action stack
    :parameters (?b1 - block ?b2 - block)
    :precondition (and (holding ?b1) (clear ?b2))
    :effect (and (on ?b1 ?b2) (clear ?b1) (hand-empty)
                 (not (holding ?b1)) (not (clear ?b2))))

  (:action unstack
    :parameters (?b1 - block ?b2 - block)
    :precondition (and (on ?b1 ?b2) (clear ?b1) (hand-empty))
    :effect (and (holding ?b1) (clear ?b2)
                 (not (on ?b1 ?b2)) (not (clear ?b1)) (not (hand-empty)))))
