; The soccer robot's objects; the goal here is the whole task (the ball kicked),
; the planner service plans for the goals of its knowledge base instead.
(define (problem msl-robot)
  (:domain msl)
  (:objects ball - thing
            west east - place
            env - component)
  (:init)
  (:goal (kicked ball)))
