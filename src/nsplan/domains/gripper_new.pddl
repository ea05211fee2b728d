;; Gripper-new: four robots, each with two grippers, carry balls between rooms.
;;
;; The IPC-1998 gripper has one robot ("Robby") and two rooms; here several robots
;; act in the same rooms, so every action names the robot that performs it. Which
;; gripper belongs to which robot is a static fact, (has-gripper ?r ?g).

(define (domain gripper-new)
  (:requirements :strips :typing)
  (:types robot gripper room ball)
  (:predicates
    (at-robot ?r - robot ?x - room)        ; robot ?r is in room ?x
    (at ?b - ball ?x - room)               ; ball ?b lies in room ?x
    (has-gripper ?r - robot ?g - gripper)  ; gripper ?g is mounted on robot ?r (static)
    (free ?g - gripper)                    ; gripper ?g holds nothing
    (carry ?g - gripper ?b - ball))        ; gripper ?g holds ball ?b

  (:action move
    :parameters (?r - robot ?from - room ?to - room)
    :precondition (at-robot ?r ?from)
    :effect (and (at-robot ?r ?to) (not (at-robot ?r ?from))))

  (:action pick
    :parameters (?r - robot ?b - ball ?x - room ?g - gripper)
    :precondition (and (has-gripper ?r ?g) (at-robot ?r ?x) (at ?b ?x) (free ?g))
    :effect (and (carry ?g ?b) (not (at ?b ?x)) (not (free ?g))))

  (:action drop
    :parameters (?r - robot ?b - ball ?x - room ?g - gripper)
    :precondition (and (has-gripper ?r ?g) (at-robot ?r ?x) (carry ?g ?b))
    :effect (and (at ?b ?x) (free ?g) (not (carry ?g ?b)))))
