; Four rooms in a row, every door open, nothing lit. The survey needs every reachable
; room lit, so the robot lights r1..r3 and shuts r4 off; the goal has a derived atom and
; a negated one.
(define (problem rooms-p01)
  (:domain rooms)
  (:objects r1 r2 r3 r4 - room)
  (:init (robot-at r1)
         (link r1 r2) (link r2 r1) (link r2 r3) (link r3 r2) (link r3 r4) (link r4 r3)
         (open r1 r2) (open r2 r1) (open r2 r3) (open r3 r2) (open r3 r4) (open r4 r3))
  (:goal (and (surveyed r3) (isolated r4) (safe) (not (danger)))))
