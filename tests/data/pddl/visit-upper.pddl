; Mixed-case object names (PDDL is case-insensitive; FD prints lower case).
(define (problem visit-upper) (:domain visit)
  (:objects P0 P1 P2 - place)
  (:init (at P0) (visited P0))
  (:goal (and (visited P2) (not (visited P1)))))
