; RoboHarness TAMP domain: geometric pick-and-place over a known object set.
;
; What it can express is what the TAMP policy can do. The one articulated change it has is pushing a
; drawer it models shut (push-shut: its front's place comes from the fixture's perceived pose and
; the drawer's slide). Nothing opens: `is-open` is a perceived fact that place-in and pick-from need
; and no action achieves, so a goal needing an open container that is closed, or opening anything,
; turning a knob or closing a door, has no plan.
(define (domain roboharness-tabletop)
  (:requirements :strips :typing)
  (:types
    entity - object
    movable location - entity   ; movable: a known graspable object; location: a fixture surface or region
    spot - object               ; a place in a carrier where one content sits beside another
  )
  (:predicates
    (on ?a - movable ?b - entity)       ; a rests on b (another movable or a surface location)
    (in ?a - movable ?r - location)     ; a is inside a receptacle region
    (clear ?x - entity)                 ; nothing rests on x
    (holding ?a - movable)
    (handempty)
    (graspable ?a - movable)            ; the object table has a grasp model for a's type
    (stackable ?b - movable)            ; b can carry another object (plate, bowl)
    (surface ?l - location)             ; l is a support surface (stove plate, cabinet top, table)
    (roomy ?l - location)               ; l holds many objects at once (the table): no clear needed
    (receptacle ?r - location)          ; r is an enclosed region (drawer interior, basket)
    (is-open ?r - location)             ; r can be reached: perceived, never achieved by an action
    (cradle ?l - location)              ; l is a tilted rest an object is laid along (a wine rack's shelf)
    (elongated ?a - movable)            ; a is tall and slender (a bottle): it can be laid in a cradle
    (carrier ?a - movable)              ; what rests in a travels with it (a pan): a may be picked up laden
    (in-carrier ?a - movable ?b - movable) ; a lies in carrier b (a carrier with spots: instead of on)
    (spot-of ?s - spot ?b - movable)    ; s is one of carrier b's spots
    (free ?s - spot)                    ; nothing sits at s
    (uses ?a - movable ?s - spot)       ; a, lying in a carrier, takes up spot s
    (spotless ?a - movable)             ; a lies in a carrier at no spot (it blocks none)
    (single ?a - movable)               ; a takes up one spot
    (double ?a - movable)               ; a takes up two (set at the centre, between them)
    (pushable ?r - location)            ; r is a drawer whose front TAMP can find and push along its slide
    (shut ?r - location)                ; r's drawer is closed (perceived within a few mm of its closed end)
  )

  (:action pick
    :parameters (?a - movable ?s - entity)
    :precondition (and (graspable ?a) (clear ?a) (handempty) (on ?a ?s))
    :effect (and (holding ?a) (clear ?s) (not (on ?a ?s)) (not (handempty))))

  (:action pick-laden
    :parameters (?a - movable ?s - entity)
    :precondition (and (graspable ?a) (carrier ?a) (handempty) (on ?a ?s))
    :effect (and (holding ?a) (clear ?s) (not (on ?a ?s)) (not (handempty))))

  (:action pick-from
    :parameters (?a - movable ?r - location)
    :precondition (and (graspable ?a) (clear ?a) (handempty) (in ?a ?r) (is-open ?r))
    :effect (and (holding ?a) (not (in ?a ?r)) (not (handempty))))

  (:action push-shut
    :parameters (?r - location)
    :precondition (and (handempty) (pushable ?r))
    :effect (and (shut ?r) (not (is-open ?r))))

  (:action place-on
    :parameters (?a - movable ?l - location)
    :precondition (and (holding ?a) (surface ?l) (clear ?l))
    :effect (and (on ?a ?l) (handempty) (not (holding ?a)) (not (clear ?l))))

  (:action place-on-roomy
    :parameters (?a - movable ?l - location)
    :precondition (and (holding ?a) (roomy ?l))
    :effect (and (on ?a ?l) (handempty) (not (holding ?a))))

  (:action place-in
    :parameters (?a - movable ?r - location)
    :precondition (and (holding ?a) (receptacle ?r) (is-open ?r))
    :effect (and (in ?a ?r) (handempty) (not (holding ?a))))

  (:action lay-on
    :parameters (?a - movable ?l - location)
    :precondition (and (holding ?a) (elongated ?a) (cradle ?l) (clear ?l))
    :effect (and (on ?a ?l) (handempty) (not (holding ?a)) (not (clear ?l))))

  (:action stack
    :parameters (?a - movable ?b - movable)
    :precondition (and (holding ?a) (stackable ?b) (clear ?b))
    :effect (and (on ?a ?b) (handempty) (not (holding ?a)) (not (clear ?b))))

  ; A carrier with spots (a pan): contents are set side by side, so something set at its centre
  ; takes up both spots and must be moved to one of them to make room for a second.
  (:action load
    :parameters (?a - movable ?b - movable ?s - spot)
    :precondition (and (holding ?a) (carrier ?b) (spot-of ?s ?b) (free ?s))
    :effect (and (in-carrier ?a ?b) (uses ?a ?s) (single ?a) (not (free ?s)) (handempty) (not (holding ?a))))

  (:action unload-0
    :parameters (?a - movable ?b - movable)
    :precondition (and (graspable ?a) (clear ?a) (handempty) (in-carrier ?a ?b) (spotless ?a))
    :effect (and (holding ?a) (not (in-carrier ?a ?b)) (not (spotless ?a)) (not (handempty))))

  (:action unload-1
    :parameters (?a - movable ?b - movable ?s - spot)
    :precondition (and (graspable ?a) (clear ?a) (handempty) (in-carrier ?a ?b) (uses ?a ?s) (single ?a))
    :effect (and (holding ?a) (free ?s) (not (uses ?a ?s)) (not (single ?a)) (not (in-carrier ?a ?b))
                 (not (handempty))))

  (:action unload-2
    :parameters (?a - movable ?b - movable ?s - spot ?t - spot)
    :precondition (and (graspable ?a) (clear ?a) (handempty) (in-carrier ?a ?b) (uses ?a ?s) (uses ?a ?t)
                       (double ?a))
    :effect (and (holding ?a) (free ?s) (free ?t) (not (uses ?a ?s)) (not (uses ?a ?t)) (not (double ?a))
                 (not (in-carrier ?a ?b)) (not (handempty))))
)
