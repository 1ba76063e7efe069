; From a, visit c: exactly three plans, (go a c), (go a b)(go b c), (go a c)(go c b).
(define (problem once-three) (:domain once)
  (:objects a b c - place)
  (:init (at a) (visited a))
  (:goal (visited c)))
