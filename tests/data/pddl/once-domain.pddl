; Every move goes to a place not visited yet, so a task has finitely many plans.
(define (domain once)
  (:requirements :strips :typing :negative-preconditions)
  (:types place)
  (:predicates (at ?p - place) (visited ?p - place))
  (:action go
    :parameters (?from ?to - place)
    :precondition (and (at ?from) (not (visited ?to)))
    :effect (and (not (at ?from)) (at ?to) (visited ?to))))
