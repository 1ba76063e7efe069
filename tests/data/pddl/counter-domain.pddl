; A binary counter: the only plan from all-zero to all-one bits has 2^n - 1 steps.
(define (domain counter)
  (:requirements :strips :typing :negative-preconditions :universal-preconditions
                 :disjunctive-preconditions :conditional-effects)
  (:types bit)
  (:predicates (one ?b - bit) (below ?lo ?hi - bit))
  (:action increment
    :parameters (?b - bit)
    :precondition (and (not (one ?b)) (forall (?c - bit) (or (not (below ?c ?b)) (one ?c))))
    :effect (and (one ?b) (forall (?c - bit) (when (below ?c ?b) (not (one ?c)))))))
