; Untyped, and "mark" constrains its parameter only negatively: any object of the task, including
; ones a compilation adds, could be marked.
(define (domain mark)
  (:requirements :strips :negative-preconditions)
  (:predicates (marked ?x))
  (:action mark
    :parameters (?x)
    :precondition (not (marked ?x))
    :effect (marked ?x)))
