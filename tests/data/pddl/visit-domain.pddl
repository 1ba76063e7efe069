; Relaxed visit domain: the robot may move between any two places (the paper's moveRelaxed).
(define (domain visit)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types place)
  (:predicates (at ?p - place) (visited ?p - place))
  (:action move-relaxed
    :parameters (?from ?to - place)
    :precondition (and (at ?from) (not (= ?from ?to)))
    :effect (and (not (at ?from)) (at ?to) (visited ?to))))
