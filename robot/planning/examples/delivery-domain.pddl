; The delivery robot of the seed's Sections 4.1-4.2: move, pickup and release
; exactly as Section 4.2 defines them.  pickup's precondition holds the
; universally quantified "for all x: object(x), not hold(x)", a quantifier over
; the finite type item, expanded over the problem's objects when grounded.
(define (domain delivery)
  (:requirements :strips :typing :negative-preconditions :universal-preconditions)
  (:types room item)
  (:predicates
    (accessible ?p - room)
    (at ?p - room)
    (isat ?item - item ?position - room)
    (hold ?item - item))

  (:action move
    :parameters (?origin - room ?dest - room)
    :precondition (and (accessible ?dest) (at ?origin) (not (at ?dest)))
    :effect (and (not (at ?origin)) (at ?dest)))

  (:action pickup
    :parameters (?position - room ?item - item)
    :precondition (and (at ?position) (isat ?item ?position)
                       (forall (?x - item) (not (hold ?x))))
    :effect (hold ?item))

  (:action release
    :parameters (?position - room ?item - item)
    :precondition (and (at ?position) (hold ?item))
    :effect (and (not (hold ?item)) (isat ?item ?position))))
