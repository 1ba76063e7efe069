; Move x to r3 and y to r1, and enter r2 holding a ball.
(define (problem carry-two) (:domain carry)
  (:objects r1 r2 r3 - room x y - ball)
  (:init (robot r1) (at x r1) (at y r2) (free) (= (total-cost) 0))
  (:goal (and (at x r3) (at y r1) (lit r2)))
  (:metric minimize (total-cost)))
