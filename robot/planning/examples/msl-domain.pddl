; The soccer robot of the simulated Middle-Size-League stack (seed Chapters 4
; and 5): find the ball, get it (in reach, lined up behind it towards the
; opponent's goal), kick it, watch it roll; patrol between two places.  Actions are carried out
; by the behaviour engine BE; the kick by the kicker KI over CAN.
(define (domain msl)
  (:requirements :strips :typing :negative-preconditions)
  (:types thing place component)
  (:predicates
    (visible ?o - thing)
    (in_reach ?o - thing)
    (aligned ?o - thing)
    (kicked ?o - thing)
    (at ?p - place)
    (blocked ?e - component))

  ; durative: drive to the middle of the field, turning, until the ball is seen
  (:action search
    :parameters (?o - thing)
    :precondition (not (visible ?o))
    :effect (visible ?o))

  ; durative: drive towards the ball until it is in reach
  (:action approach
    :parameters (?o - thing)
    :precondition (and (visible ?o) (not (in_reach ?o)))
    :effect (in_reach ?o))

  ; durative: take the spot behind the ball, facing the opponent's goal
  (:action line_up
    :parameters (?o - thing)
    :precondition (and (visible ?o) (in_reach ?o) (not (aligned ?o)))
    :effect (aligned ?o))

  ; discrete: fire the kicker
  (:action kick
    :parameters (?o - thing)
    :precondition (and (in_reach ?o) (aligned ?o))
    :effect (kicked ?o))

  ; durative: stand and watch the ball roll until it stops
  (:action watch
    :parameters (?o - thing)
    :precondition (kicked ?o)
    :effect (not (kicked ?o)))

  ; durative: drive to a place
  (:action goto
    :parameters (?p - place)
    :precondition (not (at ?p))
    :effect (at ?p)))
