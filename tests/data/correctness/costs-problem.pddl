(define (problem costs-1) (:domain costs)
  (:init (= (total-cost) 0))
  (:goal (q))
  (:metric minimize (total-cost)))
