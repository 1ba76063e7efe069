; Mark a: exactly three plans, (mark a), (mark a)(mark b), (mark b)(mark a).
(define (problem mark-two) (:domain mark)
  (:objects a b)
  (:init)
  (:goal (marked a)))
