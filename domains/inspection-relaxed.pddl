; sgplan inspection domain, relaxed encoding (paper: sparse encoding with a relaxed move).
; Any kept pose can be reached from any other; refinement reports what it learns as
; (MotionFailed ?q1 ?q2) (no trajectory found) and (Blocks ?o ?q1 ?q2) (a trajectory exists
; once ?o is inspected), and the next compile adds those facts.
(define (domain inspection-relaxed)
  (:requirements :typing :negative-preconditions :disjunctive-preconditions
                 :universal-preconditions :equality
                 :action-costs)
  (:types place pose obj)
  (:predicates
    (AtPose ?q - pose)
    (PoseIn ?q - pose ?p - place)
    (VisitedPlace ?p - place)
    (Suspicious ?o - obj)
    (Safe ?o - obj)
    (InspectPose ?o - obj ?q - pose)
    (Blocks ?o - obj ?q1 - pose ?q2 - pose)
    (HomeBase ?p - place)
    (Reported)
    (MotionFailed ?q1 - pose ?q2 - pose))
  ; Costs (sgplan.compile.costs): a move's estimated drive in centimetres; any other action
  ; ActionCost. The problem gives both, and minimises total-cost.
  (:functions (total-cost) - number
              (MoveCost ?q1 - pose ?q2 - pose) - number
              (ActionCost) - number)

  ; A move names the place its target pose lies in, so visiting it is a plain effect (a
  ; conditional effect over all places would be grounded once per place and move).
  (:action moveRelaxed
    :parameters (?q1 - pose ?q2 - pose ?p2 - place)
    :precondition (and (AtPose ?q1)
                       (not (= ?q1 ?q2))
                       (not (MotionFailed ?q1 ?q2))
                       (PoseIn ?q2 ?p2)
                       (forall (?o - obj) (or (not (Blocks ?o ?q1 ?q2)) (Safe ?o))))
    :effect (and (not (AtPose ?q1)) (AtPose ?q2) (VisitedPlace ?p2) (increase (total-cost) (MoveCost ?q1 ?q2))))

  ; Inspection poses lie in no known place until refinement samples them.
  (:action moveRelaxedToInspect
    :parameters (?q1 - pose ?q2 - pose ?o2 - obj)
    :precondition (and (AtPose ?q1)
                       (not (= ?q1 ?q2))
                       (not (MotionFailed ?q1 ?q2))
                       (InspectPose ?o2 ?q2)
                       (forall (?o - obj) (or (not (Blocks ?o ?q1 ?q2)) (Safe ?o))))
    :effect (and (not (AtPose ?q1)) (AtPose ?q2) (increase (total-cost) (MoveCost ?q1 ?q2))))

  (:action inspect
    :parameters (?o - obj ?q - pose)
    :precondition (and (AtPose ?q) (Suspicious ?o) (InspectPose ?o ?q))
    :effect (and (Safe ?o) (increase (total-cost) (ActionCost))))

  ; usable only at designated places (problem "home")
  (:action reportHome
    :parameters (?q - pose ?p - place)
    :precondition (and (AtPose ?q) (PoseIn ?q ?p) (HomeBase ?p))
    :effect (and (Reported) (increase (total-cost) (ActionCost)))))
