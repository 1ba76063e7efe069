; sgplan retrieval domain, direct encoding: the inspection-direct domain plus a hand that picks and
; places movable objects (the paper's Retrieval domain). Grasp poses and placement poses are
; optimistic like inspection poses; refinement samples them (robot positions within reach).
(define (domain retrieval-direct)
  (:requirements :typing :negative-preconditions :disjunctive-preconditions
                 :universal-preconditions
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
    (Motion ?q1 - pose ?q2 - pose)
    (Movable ?o - obj)
    (GraspPose ?o - obj ?q - pose)
    (PlacePose ?o - obj ?p - place ?q - pose)
    (Holding ?o - obj)
    (HandEmpty)
    (Moved ?o - obj)
    (ObjectAtPlace ?o - obj ?p - place))
  ; Costs (sgplan.compile.costs): a move's estimated drive in centimetres; any other action
  ; ActionCost. The problem gives both, and minimises total-cost.
  (:functions (total-cost) - number
              (MoveCost ?q1 - pose ?q2 - pose) - number
              (ActionCost) - number)

  ; A blocker stops blocking once it is safe (inspected) or moved (picked up).
  (:action move
    :parameters (?q1 - pose ?q2 - pose ?p2 - place)
    :precondition (and (AtPose ?q1)
                       (Motion ?q1 ?q2)
                       (PoseIn ?q2 ?p2)
                       (forall (?o - obj) (or (not (Blocks ?o ?q1 ?q2)) (Safe ?o) (Moved ?o))))
    :effect (and (not (AtPose ?q1)) (AtPose ?q2) (VisitedPlace ?p2) (increase (total-cost) (MoveCost ?q1 ?q2))))

  (:action moveToInspect
    :parameters (?q1 - pose ?q2 - pose ?o2 - obj)
    :precondition (and (AtPose ?q1)
                       (Motion ?q1 ?q2)
                       (InspectPose ?o2 ?q2)
                       (forall (?o - obj) (or (not (Blocks ?o ?q1 ?q2)) (Safe ?o) (Moved ?o))))
    :effect (and (not (AtPose ?q1)) (AtPose ?q2) (increase (total-cost) (MoveCost ?q1 ?q2))))

  ; Grasp and placement poses lie in no known place until refinement samples them; the robot
  ; goes to one only to pick an object still where it was, or to put down the one it holds.
  (:action moveToGrasp
    :parameters (?q1 - pose ?q2 - pose ?o2 - obj)
    :precondition (and (AtPose ?q1)
                       (Motion ?q1 ?q2)
                       (GraspPose ?o2 ?q2) (HandEmpty) (not (Moved ?o2))
                       (forall (?o - obj) (or (not (Blocks ?o ?q1 ?q2)) (Safe ?o) (Moved ?o))))
    :effect (and (not (AtPose ?q1)) (AtPose ?q2) (increase (total-cost) (MoveCost ?q1 ?q2))))

  (:action moveToPlace
    :parameters (?q1 - pose ?q2 - pose ?o2 - obj ?p2 - place)
    :precondition (and (AtPose ?q1)
                       (Motion ?q1 ?q2)
                       (PlacePose ?o2 ?p2 ?q2) (Holding ?o2)
                       (forall (?o - obj) (or (not (Blocks ?o ?q1 ?q2)) (Safe ?o) (Moved ?o))))
    :effect (and (not (AtPose ?q1)) (AtPose ?q2) (increase (total-cost) (MoveCost ?q1 ?q2))))

  (:action inspect
    :parameters (?o - obj ?q - pose)
    :precondition (and (AtPose ?q) (Suspicious ?o) (InspectPose ?o ?q))
    :effect (and (Safe ?o) (increase (total-cost) (ActionCost))))

  ; Grasp poses are sampled around the object's scene position: each object is picked once.
  (:action pick
    :parameters (?o - obj ?q - pose ?p - place)
    :precondition (and (AtPose ?q) (HandEmpty) (Movable ?o) (not (Moved ?o))
                       (GraspPose ?o ?q) (ObjectAtPlace ?o ?p)
                       (or (not (Suspicious ?o)) (Safe ?o)))
    :effect (and (not (HandEmpty)) (Holding ?o) (Moved ?o) (not (ObjectAtPlace ?o ?p))
                 (increase (total-cost) (ActionCost))))

  (:action putDown
    :parameters (?o - obj ?q - pose ?p - place)
    :precondition (and (AtPose ?q) (Holding ?o) (PlacePose ?o ?p ?q))
    :effect (and (not (Holding ?o)) (HandEmpty) (ObjectAtPlace ?o ?p) (increase (total-cost) (ActionCost))))

  ; usable only at designated places (problem "home")
  (:action reportHome
    :parameters (?q - pose ?p - place)
    :precondition (and (AtPose ?q) (PoseIn ?q ?p) (HomeBase ?p))
    :effect (and (Reported) (increase (total-cost) (ActionCost)))))
