; The delivery task of the seed's Section 4.2: the robot in room C, the letter
; in room A, the goal the letter in room D.  The seed's initial state
; I = isat(L, Room_A) and at(Room_C) omits the accessible facts that move's
; precondition needs (with them absent no plan exists); the three rooms are
; added here as accessible, as the seed's story says ("all doors are open").
(define (problem deliver-letter)
  (:domain delivery)
  (:objects room_a room_c room_d - room
            letter - item)
  (:init (isat letter room_a)
         (at room_c)
         (accessible room_a)
         (accessible room_c)
         (accessible room_d))
  (:goal (isat letter room_d)))
