; The goal holds initially: the empty plan solves it.
(define (problem visit-done) (:domain visit)
  (:objects a b - place)
  (:init (at a) (visited a))
  (:goal (visited a)))
