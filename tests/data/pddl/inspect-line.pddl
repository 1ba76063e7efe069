; home - p1 - p2 - p3 in a line, object o1 near p2; inspect o1 and come back home.
(define (problem inspect-line) (:domain inspect)
  (:objects p1 p2 p3 - place o1 - obj)
  (:init (at home) (visited home)
         (adjacent home p1) (adjacent p1 home) (adjacent p1 p2) (adjacent p2 p1)
         (adjacent p2 p3) (adjacent p3 p2)
         (near o1 p2))
  (:goal (and (safe o1) (visited p3) (at home))))
