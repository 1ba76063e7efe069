; The visit domain plus "look", an action with no :effect section. Fast Downward rejects such an
; action ("Missing fields"); some PDDL writers emit them, so the forbidding adds an :effect.
(define (domain visit)
  (:requirements :strips :typing :negative-preconditions :equality)
  (:types place)
  (:predicates (at ?p - place) (visited ?p - place))
  (:action look
    :parameters (?p - place)
    :precondition (at ?p))
  (:action move-relaxed
    :parameters (?from ?to - place)
    :precondition (and (at ?from) (not (= ?from ?to)))
    :effect (and (not (at ?from)) (at ?to) (visited ?to))))
