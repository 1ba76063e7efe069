; p3 is not connected to anything: visiting it is impossible.
(define (problem inspect-unsolvable) (:domain inspect)
  (:objects p1 p2 p3 - place o1 - obj)
  (:init (at home) (visited home)
         (adjacent home p1) (adjacent p1 home) (adjacent p1 p2) (adjacent p2 p1)
         (near o1 p2))
  (:goal (and (safe o1) (visited p3))))
