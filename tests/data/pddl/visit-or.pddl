; Disjunctive goal: visit c or d (FD compiles it into axioms).
(define (problem visit-or) (:domain visit)
  (:objects a b c d - place)
  (:init (at a) (visited a))
  (:goal (or (visited c) (visited d))))
