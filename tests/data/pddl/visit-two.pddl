; Visit b and c: the two shortest plans are a-b-c and a-c-b; longer ones detour through d.
(define (problem visit-two) (:domain visit)
  (:objects a b c d - place)
  (:init (at a) (visited a))
  (:goal (and (visited b) (visited c))))
