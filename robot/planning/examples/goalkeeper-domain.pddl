; The goalkeeper of the seed's Section 5.2 (Figure 5.3): stay in the goal, or
; grab the ball once it is in reach.  Both actions are durative: staying lasts
; until the plan is aborted, grabbing until the ball is held.
(define (domain goalkeeper)
  (:requirements :strips :typing :negative-preconditions)
  (:types thing)
  (:predicates (has_ball) (in_reach ?o - thing) (guarding))
  (:action stay_in_goal
    :parameters ()
    :precondition (not (has_ball))
    :effect (guarding))
  (:action grab
    :parameters (?o - thing)
    :precondition (and (in_reach ?o) (not (has_ball)))
    :effect (has_ball)))
