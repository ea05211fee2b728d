(define (problem types-1) (:domain types)
  (:objects c1 c2 - crate floor - place)
  (:init (free c2) (on c1 floor) (any floor))
  (:goal (on c1 c2)))
