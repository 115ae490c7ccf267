"""Words the scripted agent understands: object nouns, verbs, spatial modifiers.

Object categories are LIBERO's object class names (``akita_black_bowl``, ``flat_stove`` …): the scene
description names objects ``<category>_<n>``, so a category is what grounding matches against.
Longer phrases come first so that "wine rack" wins over "wine" and "cream cheese" over "cheese".
"""

from __future__ import annotations

NOUNS: dict[str, str] = {
    "akita black bowl": "akita_black_bowl",
    "black bowl": "akita_black_bowl",
    "white bowl": "white_bowl",
    "bowl": "bowl",  # any bowl: grounding matches every category whose head noun is bowl
    "plate": "plate",
    "dish": "plate",
    "flat stove": "flat_stove",
    "stove top": "flat_stove",
    "stovetop": "flat_stove",
    "stove": "flat_stove",
    "cooktop": "flat_stove",
    "burner": "flat_stove",
    "frying pan": "chefmate_8_frypan",
    "frypan": "chefmate_8_frypan",
    "skillet": "chefmate_8_frypan",
    "pan": "chefmate_8_frypan",
    "butter": "butter",
    "chocolate pudding": "chocolate_pudding",
    "pudding": "chocolate_pudding",
    "ramekin": "glazed_rim_porcelain_ramekin",
    "cookie box": "cookies",
    "cookies": "cookies",
    "cookie": "cookies",
    "microwave oven": "microwave",
    "microwave": "microwave",
    "ketchup": "ketchup",
    "cream cheese": "cream_cheese",
    "wine rack": "wine_rack",
    "rack": "wine_rack",
    "wine bottle": "wine_bottle",
    "bottle of wine": "wine_bottle",
    "wine": "wine_bottle",
    "alphabet soup": "alphabet_soup",
    "soup": "alphabet_soup",
    "tray": "wooden_tray",
    "popcorn": "popcorn",
    "wooden cabinet": "wooden_cabinet",
    "cabinet": "wooden_cabinet",
    "cupboard": "wooden_cabinet",
    "basket": "basket",
    "bin": "basket",
    "tomato sauce": "tomato_sauce",
    "bbq sauce": "bbq_sauce",
    "salad dressing": "salad_dressing",
    "orange juice": "orange_juice",
    "milk": "milk",
    "yellow and white mug": "white_yellow_mug",
    "white and yellow mug": "white_yellow_mug",
    "red coffee mug": "red_coffee_mug",
    "red mug": "red_coffee_mug",
    "coffee mug": "red_coffee_mug",
    "white mug": "porcelain_mug",
    "mug": "porcelain_mug",
    "black book": "black_book",
    "book": "black_book",
    "desk caddy": "desk_caddy",
    "caddy": "desk_caddy",
    "moka pot": "moka_pot",
    "macaroni and cheese": "macaroni_and_cheese",
    "mayo": "mayo",
}
PLURALS: dict[str, str] = {"bowls": "bowl", "plates": "plate", "pans": "pan", "mugs": "mug", "trays": "tray",
                           "pots": "pot"}

# Fixtures with openable parts addressed by level: "the top drawer" → part "top" of a cabinet.
DRAWER_LEVELS = ("top", "middle", "bottom")

MODIFIERS = ("left", "right", "middle", "center", "centre", "side", "remaining", "other", "front", "back",
             "rear", "leftmost", "rightmost", "open", "opened", "closed", "empty", "far", "near", "first",
             "second", "last")
QUANTIFIERS = {"both": 2, "all": -1, "two": 2, "three": 3, "all the": -1, "each": -1}

PLACE_VERBS = ("place", "put", "set", "move", "stack", "drop", "transfer", "bring", "relocate", "lay", "position",
               "return", "load", "insert", "deposit", "store", "carry", "push", "slide", "shift")
FETCH_VERBS = ("retrieve", "take", "grab", "get", "fetch", "pick up", "pick", "lift up", "lift", "remove", "collect",
               "gather")
OPEN_VERBS = ("open up", "pull open", "slide open", "swing open", "open")
CLOSE_VERBS = ("push shut", "push closed", "slide shut", "slide closed", "swing shut", "shut", "close")
ON_VERBS = ("turn on", "switch on", "power on", "activate", "ignite", "light", "start", "heat up")
OFF_VERBS = ("turn off", "switch off", "power off", "deactivate", "extinguish", "stop")
SWAP_VERBS = ("switch the position of", "switch the positions of", "swap the positions of", "swap the position of",
              "exchange the positions of", "exchange the position of", "swap", "switch places of", "exchange")

# Gerunds used after "after"/"before" ("after opening the drawer").
GERUNDS = {"placing": "place", "putting": "put", "opening": "open", "closing": "close", "turning": "turn",
           "switching": "switch", "moving": "move", "stacking": "stack", "setting": "set", "taking": "take",
           "retrieving": "retrieve", "collecting": "collect", "shutting": "shut", "activating": "activate"}

IN_PREPS = ("inside of", "inside", "into", "in")
ON_PREPS = ("on top of", "onto", "on", "atop", "over", "to")
# Placements beside a reference ("put the pudding to the right of the plate"): phrase -> relation. Sides are
# LIBERO's, as seen in its agentview image (agent/grounding.py: SIDES).
SPATIAL_PREPS: dict[str, str] = {
    "to the right of": "right_of", "on the right of": "right_of", "right of": "right_of",
    "to the right side of": "right_of", "on the right side of": "right_of",
    "to the left of": "left_of", "on the left of": "left_of", "left of": "left_of",
    "to the left side of": "left_of", "on the left side of": "left_of",
    "in front of": "front_of", "to the front of": "front_of", "at the front of": "front_of",
    "behind": "behind", "in back of": "behind", "to the back of": "behind", "at the back of": "behind",
    "next to": "next_to", "beside": "next_to", "alongside": "next_to",
}

# Fixtures whose named top region is where things are put "on" them. Others are addressed by the
# object itself: LIBERO's microwave top_side site floats 1.2 cm above its real top, so an
# On(bowl, microwave_1_top_side) check can never hold for a bowl resting there.
SURFACE_REGION_FIXTURES = ("wooden_cabinet", "flat_stove", "wine_rack", "white_cabinet", "wooden_shelf")

# The named parts LIBERO gives each fixture (its region sites, <fixture>_<n>_<suffix>). Only an agent
# without a scene description needs them: it knows the fixtures' names from start_session and guesses
# their parts from this convention (agent/grounding.py: blind_scene).
FIXTURE_PARTS: dict[str, tuple[str, ...]] = {
    "wooden_cabinet": ("top_region", "middle_region", "bottom_region", "top_side"),
    "white_cabinet": ("top_region", "middle_region", "bottom_region", "top_side"),
    "flat_stove": ("cook_region",),
    "microwave": ("heating_region", "top_side"),
    "wooden_tray": ("contain_region",),
    "basket": ("contain_region",),
    "wine_rack": ("top_region",),
    "wooden_shelf": ("top_side",),
}
# Fixtures with a door the agent opens as the object itself ("open the microwave").
DOORED_FIXTURES = ("microwave",)
