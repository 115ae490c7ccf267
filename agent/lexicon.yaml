# The words the scripted agent reads (agent/lexicon.py loads this file; agent/parsing.py uses it).
#
# categories: every object and fixture category of LIBERO's asset list (libero.libero.envs.objects,
# 49 of them; the scene description names an instance <category>_<n>). For each:
#   nouns       head nouns that name it, the usual one first ("bowl" also names every other bowl: which
#               one is meant is settled by the colour words and, in the scene, by position or size)
#   colours     its colour words; a phrase that names colours must name exactly these ("the white mug" is
#               not the yellow and white one)
#   adjectives  other words that describe it (material, brand): a phrase may use any of them
#   on / in     what "put X on / in it" targets: the suffix of one of its named regions, or omitted for
#               the object itself ("in the bowl" rests on the bowl: LIBERO's On(cream_cheese, bowl))
#   parts       its parts by region suffix: a part noun (drawer, shelf, compartment, top, burner, inside), an
#               optional position word (top/middle/bottom level, front/back/left/right side); `default` marks
#               the one meant when the position is not said ("the shelf" of a shelf with one board)
#   nests       two of them put on one place go one on the other (bowls, plates)
#   switch      it is turned on and off (a stove's knob)
#   under       the region below the fixture's shelf board ("under the cabinet shelf")
#   door        it has a door opened by opening the fixture itself ("open the microwave door")
# A word that is in none of these lists is refused by the parser, with the word and its clause named.

categories:
  # ---- movable objects --------------------------------------------------------------------------------
  akita_black_bowl: {nouns: [bowl], colours: [black], adjectives: [akita], nests: true}
  white_bowl: {nouns: [bowl], colours: [white], nests: true}
  plate: {nouns: [plate, dish], nests: true}
  glazed_rim_porcelain_ramekin: {nouns: [ramekin], adjectives: [glazed, porcelain]}
  chefmate_8_frypan: {nouns: [frying pan, fry pan, frypan, pan, skillet], adjectives: [chefmate]}
  moka_pot: {nouns: [moka pot, coffee pot, espresso pot, espresso maker, coffee maker, pot]}
  porcelain_mug: {nouns: [mug, cup], colours: [white], adjectives: [porcelain]}
  red_coffee_mug: {nouns: [mug, coffee mug, cup, coffee cup], colours: [red]}
  white_yellow_mug: {nouns: [mug, cup], colours: [white, yellow]}
  black_book: {nouns: [book], colours: [black]}
  yellow_book: {nouns: [book], colours: [yellow]}
  wine_bottle: {nouns: [wine bottle, wine, bottle of wine, bottle]}
  alphabet_soup: {nouns: [alphabet soup, soup, soup can]}
  bbq_sauce: {nouns: [bbq sauce, barbecue sauce, barbeque sauce, sauce]}
  butter: {nouns: [butter, stick of butter, butter stick]}
  cherries: {nouns: [cherries, cherry]}
  chocolate_pudding: {nouns: [chocolate pudding, pudding]}
  cookies: {nouns: [cookies, cookie box, box of cookies, cookie, biscuits]}
  corn: {nouns: [corn, can of corn]}
  cream_cheese: {nouns: [cream cheese, cream cheese box]}
  ketchup: {nouns: [ketchup, ketchup bottle]}
  macaroni_and_cheese: {nouns: [macaroni and cheese, mac and cheese, macaroni]}
  mayo: {nouns: [mayo, mayonnaise]}
  milk: {nouns: [milk, milk carton]}
  new_salad_dressing: {nouns: [salad dressing, dressing]}
  salad_dressing: {nouns: [salad dressing, dressing]}
  orange_juice: {nouns: [orange juice, juice]}
  popcorn: {nouns: [popcorn]}
  tomato_sauce: {nouns: [tomato sauce, sauce]}
  # ---- fixtures and containers ------------------------------------------------------------------------
  basket: {nouns: [basket, bin], in: contain_region, parts: {contain_region: {part: inside}}}
  wooden_tray: {nouns: [tray, serving tray], adjectives: [wooden, wood], in: contain_region, "on": contain_region,
                parts: {contain_region: {part: inside}}}
  desk_caddy: {nouns: [caddy, desk caddy, desk organizer, organizer], parts: {
      front_contain_region: {part: compartment, side: front}, back_contain_region: {part: compartment, side: back},
      left_contain_region: {part: compartment, side: left}, right_contain_region: {part: compartment, side: right}}}
  flat_stove: {nouns: [stove, flat stove, stovetop, stove top, cooktop, hob, burner], "on": cook_region, switch: true,
               parts: {cook_region: {part: burner}}}
  # no top part: LIBERO's microwave top_side site floats 1.2 cm above the real top, so a thing resting there
  # never satisfies On(x, microwave_1_top_side); "on the microwave" is On(x, microwave_1)
  microwave: {nouns: [microwave, microwave oven], in: heating_region, door: true,
              parts: {heating_region: {part: inside}}}
  wooden_cabinet: {nouns: [cabinet, cupboard, chest of drawers, drawer unit], adjectives: [wooden, wood],
                   "on": top_side, parts: {
      top_region: {part: drawer, level: top}, middle_region: {part: drawer, level: middle},
      bottom_region: {part: drawer, level: bottom}, top_side: {part: top}}}
  white_cabinet: {nouns: [cabinet, cupboard, chest of drawers, drawer unit], colours: [white], "on": top_side, parts: {
      top_region: {part: drawer, level: top}, middle_region: {part: drawer, level: middle},
      bottom_region: {part: drawer, level: bottom}, top_side: {part: top}}}
  short_cabinet: {nouns: [cabinet, cupboard, chest of drawers, drawer unit], parts: {
      top_region: {part: drawer, level: top}, middle_region: {part: drawer, level: middle},
      bottom_region: {part: drawer, level: bottom}}}
  slide_cabinet: {nouns: [cabinet, cupboard, sliding cabinet], adjectives: [sliding]}
  # LIBERO's own instructions call its two-layer shelf "the cabinet" and its upper level "the cabinet shelf"
  # (one shelf board between two levels: "the shelf" is the level on it, "under the shelf" the one below)
  wooden_two_layer_shelf: {nouns: [shelf, shelf unit, shelving unit, two layer shelf, cabinet, cupboard],
                           adjectives: [wooden, wood], "on": top_side, under: bottom_region, parts: {
      top_side: {part: top}, top_region: {part: shelf, level: top, default: true},
      bottom_region: {part: shelf, level: bottom}}}
  wooden_shelf: {nouns: [shelf, shelf unit, shelving unit, bookshelf], adjectives: [wooden, wood], "on": top_side,
                 parts: {top_side: {part: top}, top_region: {part: shelf, level: top},
                         middle_region: {part: shelf, level: middle}, bottom_region: {part: shelf, level: bottom}}}
  wine_rack: {nouns: [wine rack, rack, bottle rack], "on": top_region, in: top_region,
              parts: {top_region: {part: top}}}
  rack: {nouns: [rack, dish rack]}
  white_storage_box: {nouns: [storage box, storage bin], colours: [white], "on": top_side, parts: {
      top_side: {part: top}, left_side: {part: side, side: left}, right_side: {part: side, side: right}}}
  bowl_drainer: {nouns: [bowl drainer, drainer, dish drainer, drying rack], parts: {
      left_region: {part: slot, side: left}, right_region: {part: slot, side: right}}}
  dining_set_group: {nouns: [dining set, place setting], parts: {center_region: {part: inside}}}
  short_fridge: {nouns: [fridge, refrigerator, mini fridge], door: true, parts: {
      upper_region: {part: shelf, level: top}, middle_region: {part: shelf, level: middle},
      lower_region: {part: shelf, level: bottom}}}
  window: {nouns: [window]}
  faucet: {nouns: [faucet, tap]}
  basin_faucet: {nouns: [faucet, tap, basin faucet]}

# The nouns of parts ("the top drawer", "the back compartment of the caddy", "the cabinet shelf").
part_nouns: {drawer: drawer, drawers: drawer, compartment: compartment, compartments: compartment,
             section: compartment, slot: compartment, shelf: shelf, shelves: shelf, level: shelf, layer: shelf,
             door: door, burner: burner, top: top, surface: top, inside: inside, interior: inside}

# Containers a phrase may name around the object itself: "the can of alphabet soup", "the ketchup bottle".
packaging: [can, tin, box, carton, bottle, jar, tub, pack, packet, bag, container, stick]

# Irregular plurals; a regular one adds -s or -es.
plurals: {cherries: cherries, shelves: shelf, boxes: box, dishes: dish, knives: knife}

verbs:
  # put something somewhere (a destination must follow)
  place: [place, put, set, stand, move, stack, drop, transfer, bring, relocate, lay, position, return, load,
          insert, deposit, store, carry, slide, shift, slot, tuck, pop, pack, stow, rest, leave, nest, push]
  # take hold of something (its destination comes later, or in a directional phrase: "get X into Y")
  fetch: [pick up, pick, take, grab, get, fetch, retrieve, lift, remove, hold, grasp, seize]
  # bring together: a place said with them is where they go ("collect the other bowl on the cabinet")
  gather: [collect, gather, round up]
  open: [open, pull open, slide open, swing open]
  close: [close, shut, push shut, push closed, slide shut, slide closed, swing shut]
  turn_on: [turn on, switch on, power on, activate, ignite, light, start, fire up]
  turn_off: [turn off, switch off, power off, deactivate, extinguish, stop]
  swap: [swap, switch, exchange, interchange, trade]
  # "X goes on Y", "X should go in Y", "X belongs on Y": the subject is what moves
  go: [go, goes, belong, belongs, sit, sits, end up, ends up]

# Verb forms (the parser also tries the regular -s, -ed, -ing endings).
inflections: {put: put, set: set, shut: shut, took: take, taken: take, got: get, gotten: get, brought: bring,
              laid: lay, left: leave, held: hold, went: go, gone: go, placing: place, putting: put,
              setting: set, shutting: shut, dropping: drop, stopping: stop, slotting: slot, popping: pop,
              getting: get, sitting: sit, swapping: swap, grabbing: grab, lifting: lift, stacking: stack}

# Particles: "pick X up", "turn X on", "pull X open", "set X down".
particles:
  up: [pick, lift, open, pick up]
  "on": [turn, switch, power]
  "off": [turn, switch, power]
  open: [pull, slide, swing, push, get]
  shut: [push, slide, swing, pull]
  closed: [push, slide, swing, pull]
  down: [set, put, place, lay]

prepositions:
  # where something goes (after a placing verb) or is (describing an object)
  on_top: [on top of, atop]
  "on": [on to, onto, "on", upon, over]
  in: [inside of, inside, into, in to, in, within]
  under: [underneath, beneath, under, below]
  next_to: [next to, beside, besides, alongside, near, by, close to, adjacent to, nearby]
  left_of: [to the left of, on the left of, on the left side of, to the left side of, left of, at the left of,
            on the left hand side of, to the left hand side of]
  right_of: [to the right of, on the right of, on the right side of, to the right side of, right of,
             at the right of, on the right hand side of, to the right hand side of]
  front_of: [in front of, to the front of, at the front of, on the front of]
  behind: [behind, in back of, to the back of, at the back of, at the rear of, to the rear of]
  between: [between, in between]
  # where something is taken from (describes the object)
  from: [from, off of, "off", out of, away from]
  # directional: a fetch verb's destination ("get the butter into the basket")
  directional: [into, onto, on to, in to, over to, to, towards, toward]

# Words for where an object is among others of its kind, or in the scene.
# Sides are LIBERO's, the view of its agentview camera across the table from the robot: the front is toward
# the camera, the back toward the robot; near and far are said of the robot (agent/grounding.py).
positions:
  left: [left, leftmost, left hand, left most]
  right: [right, rightmost, right hand, right most]
  front: [front, frontmost, front most]
  back: [back, rear, backmost, back most, rearmost, hindmost]
  near: [near, nearest, closest, nearer, closer]
  far: [far, farthest, furthest, farther, further]
  middle: [middle, center, centre, central, centermost, centremost, midmost]
  side: [side]
  top: [top, topmost, upper, uppermost, highest]
  bottom: [bottom, bottommost, lower, lowest]
sizes:
  large: [big, bigger, biggest, large, larger, largest, huge]
  small: [small, smaller, smallest, little, tiny]
  tall: [tall, taller, tallest]
  short: [short, shorter, shortest]
states: {open: [open, opened, pulled out], closed: [closed, shut], empty: [empty], full: [full]}
ordinals: {first: 1, second: 2, third: 3, last: -1}
numbers: {one: 1, two: 2, three: 3, four: 4, five: 5, both: 2, pair: 2}
quantifiers: {all: -1, every: -1, each: -1, both: 2}

# Words that change nothing in a command: discourse markers, hedges, manner adverbs, articles.
fillers: [please, kindly, carefully, gently, gingerly, slowly, quickly, neatly, just, simply, also, now, then,
          finally, lastly, afterwards, afterward, subsequently, eventually, ok, okay, alright, right away, too,
          as well, again, around, safely, properly, exactly, precisely, immediately, directly, right now]
# Adverbial particles that only point the motion: dropped before a preposition or at the end of a clause
# ("put the bowl up on top of the cabinet", "set it down on the plate", "move it over to the stove").
directional_particles: [up, down, over, away, across, out]

# How a request is framed around the command: stripped at the start or end of a sentence or clause.
frames:
  head: [please, kindly, could you please, could you, can you please, can you, would you please, would you,
         will you please, will you, would you mind, do you mind, i need you to, i want you to,
         i would like you to, i'd like you to, we need you to, we want you to, i need you to please,
         your task is to, your job is to, your goal is to, the task is to, the goal is to, the job is to,
         go ahead and, try to, make sure to, make sure you, be sure to, remember to, you should, you need to,
         you must, you can, let us, let's, now, ok, okay, alright, and then, then, next, first, firstly,
         finally, lastly, also, and]
  tail: [please, for me, for me please, thanks, thank you, if you can, if you could, if possible,
         when you get a chance, when you can, afterwards, afterward, after that, next, then, too, as well,
         now, at the end, at last, in the end]

# Sequencing between clauses.
sequence:
  separators: [",", ";", and then, and after that, after that, and afterwards, then, and finally, and lastly,
               and next, and, finally, lastly, next, afterwards, followed by]
  after: [after, once, when, as soon as]     # "after putting X …, do Y": the gerund clause comes first
  before: [before, prior to, until]
