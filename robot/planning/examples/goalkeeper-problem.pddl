; The goalkeeper's situation of Figure 5.3: the ball has stopped within reach, so
; grabbing it is the plan (P2); the agent replaces this initial state with what the
; grounded predicates measure at each tick (tests/planning/test_goalkeeper_hysteresis.py).
(define (problem keep-goal)
  (:domain goalkeeper)
  (:objects ball - thing)
  (:init (in_reach ball))
  (:goal (has_ball)))
