; Direct encoding (move only between adjacent places) with an inspection action and a domain
; constant (home).
(define (domain inspect)
  (:requirements :strips :typing)
  (:types place obj)
  (:constants home - place)
  (:predicates (at ?p - place) (adjacent ?p ?q - place) (visited ?p - place)
               (near ?o - obj ?p - place) (safe ?o - obj))
  (:action move
    :parameters (?from ?to - place)
    :precondition (and (at ?from) (adjacent ?from ?to))
    :effect (and (not (at ?from)) (at ?to) (visited ?to)))
  (:action inspect
    :parameters (?o - obj ?p - place)
    :precondition (and (at ?p) (near ?o ?p))
    :effect (safe ?o))
  (:action wait
    :parameters ()
    :precondition (at home)
    :effect (visited home)))
