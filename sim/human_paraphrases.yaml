# Human-style paraphrases of every LIBERO (five suites) and roboharness_lh instruction, for the language
# benchmark (`roboharness bench language`) and the perturbation suite's language category.
#
# Written by hand, before and independently of the scripted agent's parser (agent/parsing.py), in the
# ways people reword a request: politeness frames, synonyms, reordering, passive voice, "first ... then
# ...", extra words. Each paraphrase means what its original task's instruction means.
#
# split: each task's paraphrases were divided half `dev`, half `test` by a seeded shuffle (random.Random(23)),
# not by hand. `dev` may be read to improve the parser. `test` is REPORTED ONLY, NEVER TUNED ON: no parser
# rule, lexicon entry or test is written from a `test` paraphrase. The perturbation suite draws its
# paraphrased instructions from the `test` half (sim/perturbations.py).
#
# level: how far the wording moves from the original (the perturbation's severity picks up to it):
# 1 wording (synonyms, extra words), 2 a conversational frame too, 3 the sentence restructured.

- suite: libero_goal
  task: open_the_middle_drawer_of_the_cabinet
  original: "open the middle drawer of the cabinet"
  paraphrases:
    - {split: dev, level: 2, text: "Please pull open the cabinet's middle drawer."}
    - {split: test, level: 3, text: "The middle drawer of the cupboard needs to be opened."}
- suite: libero_goal
  task: put_the_bowl_on_the_stove
  original: "put the bowl on the stove"
  paraphrases:
    - {split: test, level: 2, text: "Could you set the bowl on top of the stove?"}
    - {split: dev, level: 1, text: "Move the black bowl over to the stove."}
- suite: libero_goal
  task: put_the_wine_bottle_on_top_of_the_cabinet
  original: "put the wine bottle on top of the cabinet"
  paraphrases:
    - {split: test, level: 3, text: "Take the bottle of wine and stand it on top of the cabinet."}
    - {split: dev, level: 3, text: "I'd like the wine bottle placed on the top of the cabinet, please."}
- suite: libero_goal
  task: open_the_top_drawer_and_put_the_bowl_inside
  original: "open the top drawer and put the bowl inside"
  paraphrases:
    - {split: dev, level: 3, text: "First open the top drawer, then place the bowl in it."}
    - {split: test, level: 2, text: "Pull the top drawer open and put the bowl inside of it."}
- suite: libero_goal
  task: put_the_bowl_on_top_of_the_cabinet
  original: "put the bowl on top of the cabinet"
  paraphrases:
    - {split: dev, level: 1, text: "Put the bowl up on top of the cupboard."}
    - {split: test, level: 2, text: "Would you please place the bowl on the cabinet top?"}
- suite: libero_goal
  task: push_the_plate_to_the_front_of_the_stove
  original: "push the plate to the front of the stove"
  paraphrases:
    - {split: dev, level: 3, text: "Slide the plate so it sits in front of the stove."}
    - {split: test, level: 2, text: "Push the plate forward to the front of the stove, please."}
- suite: libero_goal
  task: put_the_cream_cheese_in_the_bowl
  original: "put the cream cheese in the bowl"
  paraphrases:
    - {split: dev, level: 1, text: "Place the cream cheese inside the bowl."}
    - {split: test, level: 2, text: "Can you drop the cream cheese into the bowl for me?"}
- suite: libero_goal
  task: turn_on_the_stove
  original: "turn on the stove"
  paraphrases:
    - {split: test, level: 1, text: "Switch the stove on."}
    - {split: dev, level: 2, text: "Please turn the stove on."}
- suite: libero_goal
  task: put_the_bowl_on_the_plate
  original: "put the bowl on the plate"
  paraphrases:
    - {split: test, level: 1, text: "Set the bowl down on the plate."}
    - {split: dev, level: 3, text: "The bowl should go on the plate."}
- suite: libero_goal
  task: put_the_wine_bottle_on_the_rack
  original: "put the wine bottle on the rack"
  paraphrases:
    - {split: dev, level: 1, text: "Place the bottle of wine onto the wine rack."}
    - {split: test, level: 2, text: "Could you put the wine bottle up on the rack, please?"}
- suite: libero_10
  task: LIVING_ROOM_SCENE2_put_both_the_alphabet_soup_and_the_tomato_sauce_in_the_basket
  original: "put both the alphabet soup and the tomato sauce in the basket"
  paraphrases:
    - {split: dev, level: 1, text: "Put the alphabet soup and the tomato sauce into the basket."}
    - {split: test, level: 3, text: "Both the tomato sauce and the alphabet soup need to go in the basket."}
- suite: libero_10
  task: LIVING_ROOM_SCENE2_put_both_the_cream_cheese_box_and_the_butter_in_the_basket
  original: "put both the cream cheese box and the butter in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Get the cream cheese box and the butter into the basket."}
    - {split: dev, level: 2, text: "Could you put the butter and the box of cream cheese in the basket?"}
- suite: libero_10
  task: KITCHEN_SCENE3_turn_on_the_stove_and_put_the_moka_pot_on_it
  original: "turn on the stove and put the moka pot on it"
  paraphrases:
    - {split: test, level: 3, text: "Switch on the stove, then set the moka pot on top of it."}
    - {split: dev, level: 1, text: "Turn the stove on and place the moka pot on the stove."}
- suite: libero_10
  task: KITCHEN_SCENE4_put_the_black_bowl_in_the_bottom_drawer_of_the_cabinet_and_close_it
  original: "put the black bowl in the bottom drawer of the cabinet and close it"
  paraphrases:
    - {split: dev, level: 3, text: "Place the black bowl into the cabinet's bottom drawer, then shut the drawer."}
    - {split: test, level: 2, text: "Put the black bowl inside the bottom drawer of the cupboard and close the drawer afterwards."}
- suite: libero_10
  task: LIVING_ROOM_SCENE5_put_the_white_mug_on_the_left_plate_and_put_the_yellow_and_white_mug_on_the_right_plate
  original: "put the white mug on the left plate and put the yellow and white mug on the right plate"
  paraphrases:
    - {split: test, level: 3, text: "Place the white mug on the plate on the left, and the yellow and white mug on the plate on the right."}
    - {split: dev, level: 3, text: "Put the white mug onto the left plate, then put the yellow-and-white mug onto the right one."}
- suite: libero_10
  task: STUDY_SCENE1_pick_up_the_book_and_place_it_in_the_back_compartment_of_the_caddy
  original: "pick up the book and place it in the back compartment of the caddy"
  paraphrases:
    - {split: test, level: 2, text: "Grab the book and put it into the caddy's back compartment."}
    - {split: dev, level: 2, text: "Take the book and slot it into the back compartment of the desk caddy."}
- suite: libero_10
  task: LIVING_ROOM_SCENE6_put_the_white_mug_on_the_plate_and_put_the_chocolate_pudding_to_the_right_of_the_plate
  original: "put the white mug on the plate and put the chocolate pudding to the right of the plate"
  paraphrases:
    - {split: test, level: 3, text: "Set the white mug on the plate, then put the chocolate pudding just to the right of the plate."}
    - {split: dev, level: 2, text: "Place the white mug onto the plate and the chocolate pudding on the right side of the plate."}
- suite: libero_10
  task: LIVING_ROOM_SCENE1_put_both_the_alphabet_soup_and_the_cream_cheese_box_in_the_basket
  original: "put both the alphabet soup and the cream cheese box in the basket"
  paraphrases:
    - {split: dev, level: 2, text: "Put the alphabet soup and the cream cheese box in the basket, please."}
    - {split: test, level: 3, text: "The alphabet soup and the cream cheese box both belong in the basket."}
- suite: libero_10
  task: KITCHEN_SCENE8_put_both_moka_pots_on_the_stove
  original: "put both moka pots on the stove"
  paraphrases:
    - {split: dev, level: 1, text: "Place the two moka pots on the stove."}
    - {split: test, level: 2, text: "Could you put each of the moka pots onto the stove?"}
- suite: libero_10
  task: KITCHEN_SCENE6_put_the_yellow_and_white_mug_in_the_microwave_and_close_it
  original: "put the yellow and white mug in the microwave and close it"
  paraphrases:
    - {split: test, level: 3, text: "Put the yellow and white mug inside the microwave, then shut the microwave door."}
    - {split: dev, level: 1, text: "Place the white and yellow mug in the microwave and close the microwave."}
- suite: libero_90
  task: KITCHEN_SCENE10_close_the_top_drawer_of_the_cabinet
  original: "close the top drawer of the cabinet"
  paraphrases:
    - {split: dev, level: 1, text: "Shut the top drawer of the cabinet."}
    - {split: test, level: 2, text: "Please push the cabinet's top drawer closed."}
- suite: libero_90
  task: KITCHEN_SCENE10_close_the_top_drawer_of_the_cabinet_and_put_the_black_bowl_on_top_of_it
  original: "close the top drawer of the cabinet and put the black bowl on top of it"
  paraphrases:
    - {split: dev, level: 3, text: "First close the top drawer of the cabinet, then set the black bowl on top of the cabinet."}
    - {split: test, level: 3, text: "Shut the cabinet's top drawer and then put the black bowl on top of it."}
- suite: libero_90
  task: KITCHEN_SCENE10_put_the_black_bowl_in_the_top_drawer_of_the_cabinet
  original: "put the black bowl in the top drawer of the cabinet"
  paraphrases:
    - {split: test, level: 1, text: "Place the black bowl inside the top drawer of the cabinet."}
    - {split: dev, level: 3, text: "The black bowl goes into the top drawer of the cupboard."}
- suite: libero_90
  task: KITCHEN_SCENE10_put_the_butter_at_the_back_in_the_top_drawer_of_the_cabinet_and_close_it
  original: "put the butter at the back in the top drawer of the cabinet and close it"
  paraphrases:
    - {split: test, level: 3, text: "Put the butter that is at the back into the top drawer of the cabinet, then close the drawer."}
    - {split: dev, level: 3, text: "Grab the butter in the back, put it in the top drawer of the cabinet and shut the drawer."}
- suite: libero_90
  task: KITCHEN_SCENE10_put_the_butter_at_the_front_in_the_top_drawer_of_the_cabinet_and_close_it
  original: "put the butter at the front in the top drawer of the cabinet and close it"
  paraphrases:
    - {split: test, level: 1, text: "Place the front butter in the top drawer of the cabinet and close it."}
    - {split: dev, level: 2, text: "Could you put the butter at the front inside the cabinet's top drawer and then close the drawer?"}
- suite: libero_90
  task: KITCHEN_SCENE10_put_the_chocolate_pudding_in_the_top_drawer_of_the_cabinet_and_close_it
  original: "put the chocolate pudding in the top drawer of the cabinet and close it"
  paraphrases:
    - {split: dev, level: 1, text: "Put the chocolate pudding into the top drawer of the cabinet and shut it."}
    - {split: test, level: 3, text: "Place the pudding in the cabinet's top drawer, and close that drawer afterwards."}
- suite: libero_90
  task: KITCHEN_SCENE1_open_the_bottom_drawer_of_the_cabinet
  original: "open the bottom drawer of the cabinet"
  paraphrases:
    - {split: test, level: 1, text: "Pull open the bottom drawer of the cabinet."}
    - {split: dev, level: 2, text: "Would you open the cupboard's bottom drawer?"}
- suite: libero_90
  task: KITCHEN_SCENE1_open_the_top_drawer_of_the_cabinet
  original: "open the top drawer of the cabinet"
  paraphrases:
    - {split: test, level: 1, text: "Open up the top drawer of the cabinet."}
    - {split: dev, level: 3, text: "I need the top drawer of the cabinet opened."}
- suite: libero_90
  task: KITCHEN_SCENE1_open_the_top_drawer_of_the_cabinet_and_put_the_bowl_in_it
  original: "open the top drawer of the cabinet and put the bowl in it"
  paraphrases:
    - {split: dev, level: 3, text: "Open the cabinet's top drawer, then put the bowl inside."}
    - {split: test, level: 2, text: "Pull the top drawer of the cabinet open and drop the bowl in it."}
- suite: libero_90
  task: KITCHEN_SCENE1_put_the_black_bowl_on_the_plate
  original: "put the black bowl on the plate"
  paraphrases:
    - {split: dev, level: 1, text: "Place the black bowl onto the plate."}
    - {split: test, level: 2, text: "Kindly set the black bowl on the plate."}
- suite: libero_90
  task: KITCHEN_SCENE1_put_the_black_bowl_on_top_of_the_cabinet
  original: "put the black bowl on top of the cabinet"
  paraphrases:
    - {split: dev, level: 1, text: "Put the black bowl up on top of the cabinet."}
    - {split: test, level: 2, text: "Lift the black bowl onto the top of the cupboard."}
- suite: libero_90
  task: KITCHEN_SCENE2_open_the_top_drawer_of_the_cabinet
  original: "open the top drawer of the cabinet"
  paraphrases:
    - {split: dev, level: 2, text: "Slide the top drawer of the cabinet open."}
    - {split: test, level: 2, text: "Open the topmost drawer of the cabinet, please."}
- suite: libero_90
  task: KITCHEN_SCENE2_put_the_black_bowl_at_the_back_on_the_plate
  original: "put the black bowl at the back on the plate"
  paraphrases:
    - {split: test, level: 1, text: "Put the back black bowl onto the plate."}
    - {split: dev, level: 3, text: "Take the black bowl at the back and place it on the plate."}
- suite: libero_90
  task: KITCHEN_SCENE2_put_the_black_bowl_at_the_front_on_the_plate
  original: "put the black bowl at the front on the plate"
  paraphrases:
    - {split: dev, level: 1, text: "Put the frontmost black bowl on the plate."}
    - {split: test, level: 3, text: "Pick up the black bowl that's at the front and set it on the plate."}
- suite: libero_90
  task: KITCHEN_SCENE2_put_the_middle_black_bowl_on_the_plate
  original: "put the middle black bowl on the plate"
  paraphrases:
    - {split: test, level: 1, text: "Put the black bowl in the middle on the plate."}
    - {split: dev, level: 2, text: "Move the center black bowl onto the plate, please."}
- suite: libero_90
  task: KITCHEN_SCENE2_put_the_middle_black_bowl_on_top_of_the_cabinet
  original: "put the middle black bowl on top of the cabinet"
  paraphrases:
    - {split: dev, level: 1, text: "Place the middle black bowl on the top of the cabinet."}
    - {split: test, level: 3, text: "The black bowl in the middle should be put on top of the cupboard."}
- suite: libero_90
  task: KITCHEN_SCENE2_stack_the_black_bowl_at_the_front_on_the_black_bowl_in_the_middle
  original: "stack the black bowl at the front on the black bowl in the middle"
  paraphrases:
    - {split: dev, level: 1, text: "Stack the front black bowl on top of the middle black bowl."}
    - {split: test, level: 3, text: "Put the black bowl at the front onto the one in the middle."}
- suite: libero_90
  task: KITCHEN_SCENE2_stack_the_middle_black_bowl_on_the_back_black_bowl
  original: "stack the middle black bowl on the back black bowl"
  paraphrases:
    - {split: test, level: 1, text: "Stack the black bowl in the middle onto the black bowl at the back."}
    - {split: dev, level: 3, text: "Take the middle black bowl and stack it on the rear black bowl."}
- suite: libero_90
  task: KITCHEN_SCENE3_put_the_frying_pan_on_the_stove
  original: "put the frying pan on the stove"
  paraphrases:
    - {split: test, level: 1, text: "Set the frying pan on the stove."}
    - {split: dev, level: 2, text: "Could you place the skillet onto the stove?"}
- suite: libero_90
  task: KITCHEN_SCENE3_put_the_moka_pot_on_the_stove
  original: "put the moka pot on the stove"
  paraphrases:
    - {split: test, level: 1, text: "Place the moka pot on top of the stove."}
    - {split: dev, level: 2, text: "Put the coffee pot on the stove, please."}
- suite: libero_90
  task: KITCHEN_SCENE3_turn_on_the_stove
  original: "turn on the stove"
  paraphrases:
    - {split: dev, level: 1, text: "Switch on the stove."}
    - {split: test, level: 2, text: "Can you turn the stove on?"}
- suite: libero_90
  task: KITCHEN_SCENE3_turn_on_the_stove_and_put_the_frying_pan_on_it
  original: "turn on the stove and put the frying pan on it"
  paraphrases:
    - {split: test, level: 3, text: "Turn the stove on, then put the frying pan on top of it."}
    - {split: dev, level: 1, text: "Switch on the stove and set the pan on it."}
- suite: libero_90
  task: KITCHEN_SCENE4_close_the_bottom_drawer_of_the_cabinet
  original: "close the bottom drawer of the cabinet"
  paraphrases:
    - {split: test, level: 1, text: "Shut the cabinet's bottom drawer."}
    - {split: dev, level: 2, text: "Please close the bottom drawer of the cupboard."}
- suite: libero_90
  task: KITCHEN_SCENE4_close_the_bottom_drawer_of_the_cabinet_and_open_the_top_drawer
  original: "close the bottom drawer of the cabinet and open the top drawer"
  paraphrases:
    - {split: test, level: 3, text: "First shut the bottom drawer of the cabinet, then open the top one."}
    - {split: dev, level: 2, text: "Close the bottom drawer of the cabinet and pull the top drawer open."}
- suite: libero_90
  task: KITCHEN_SCENE4_put_the_black_bowl_in_the_bottom_drawer_of_the_cabinet
  original: "put the black bowl in the bottom drawer of the cabinet"
  paraphrases:
    - {split: test, level: 1, text: "Place the black bowl into the bottom drawer of the cabinet."}
    - {split: dev, level: 2, text: "Could you put the black bowl in the cabinet's bottom drawer?"}
- suite: libero_90
  task: KITCHEN_SCENE4_put_the_black_bowl_on_top_of_the_cabinet
  original: "put the black bowl on top of the cabinet"
  paraphrases:
    - {split: dev, level: 1, text: "Set the black bowl on top of the cabinet."}
    - {split: test, level: 1, text: "Put the black bowl onto the cabinet top."}
- suite: libero_90
  task: KITCHEN_SCENE4_put_the_wine_bottle_in_the_bottom_drawer_of_the_cabinet
  original: "put the wine bottle in the bottom drawer of the cabinet"
  paraphrases:
    - {split: test, level: 1, text: "Put the bottle of wine into the bottom drawer of the cabinet."}
    - {split: dev, level: 3, text: "The wine bottle needs to go in the cabinet's bottom drawer."}
- suite: libero_90
  task: KITCHEN_SCENE4_put_the_wine_bottle_on_the_wine_rack
  original: "put the wine bottle on the wine rack"
  paraphrases:
    - {split: dev, level: 1, text: "Place the wine bottle onto the wine rack."}
    - {split: test, level: 2, text: "Please put the bottle of wine on the rack."}
- suite: libero_90
  task: KITCHEN_SCENE5_close_the_top_drawer_of_the_cabinet
  original: "close the top drawer of the cabinet"
  paraphrases:
    - {split: dev, level: 2, text: "Push the top drawer of the cabinet shut."}
    - {split: test, level: 2, text: "Close the cabinet's top drawer, please."}
- suite: libero_90
  task: KITCHEN_SCENE5_put_the_black_bowl_in_the_top_drawer_of_the_cabinet
  original: "put the black bowl in the top drawer of the cabinet"
  paraphrases:
    - {split: dev, level: 1, text: "Put the black bowl inside the cabinet's top drawer."}
    - {split: test, level: 2, text: "Place the black bowl in the top drawer of the cupboard for me."}
- suite: libero_90
  task: KITCHEN_SCENE5_put_the_black_bowl_on_the_plate
  original: "put the black bowl on the plate"
  paraphrases:
    - {split: test, level: 1, text: "Move the black bowl onto the plate."}
    - {split: dev, level: 2, text: "Would you mind putting the black bowl on the plate?"}
- suite: libero_90
  task: KITCHEN_SCENE5_put_the_black_bowl_on_top_of_the_cabinet
  original: "put the black bowl on top of the cabinet"
  paraphrases:
    - {split: dev, level: 1, text: "Put the black bowl on the cabinet."}
    - {split: test, level: 2, text: "Place the black bowl up on top of the cabinet, please."}
- suite: libero_90
  task: KITCHEN_SCENE5_put_the_ketchup_in_the_top_drawer_of_the_cabinet
  original: "put the ketchup in the top drawer of the cabinet"
  paraphrases:
    - {split: dev, level: 1, text: "Put the ketchup bottle in the top drawer of the cabinet."}
    - {split: test, level: 1, text: "Place the ketchup into the cabinet's top drawer."}
- suite: libero_90
  task: KITCHEN_SCENE6_close_the_microwave
  original: "close the microwave"
  paraphrases:
    - {split: dev, level: 1, text: "Shut the microwave."}
    - {split: test, level: 2, text: "Please close the microwave door."}
- suite: libero_90
  task: KITCHEN_SCENE6_put_the_yellow_and_white_mug_to_the_front_of_the_white_mug
  original: "put the yellow and white mug to the front of the white mug"
  paraphrases:
    - {split: dev, level: 1, text: "Place the yellow and white mug in front of the white mug."}
    - {split: test, level: 2, text: "Put the yellow-and-white mug just in front of the white mug, please."}
- suite: libero_90
  task: KITCHEN_SCENE7_open_the_microwave
  original: "open the microwave"
  paraphrases:
    - {split: test, level: 1, text: "Open the microwave door."}
    - {split: dev, level: 2, text: "Could you open up the microwave?"}
- suite: libero_90
  task: KITCHEN_SCENE7_put_the_white_bowl_on_the_plate
  original: "put the white bowl on the plate"
  paraphrases:
    - {split: dev, level: 1, text: "Place the white bowl onto the plate."}
    - {split: test, level: 2, text: "Set the white bowl down on the plate, please."}
- suite: libero_90
  task: KITCHEN_SCENE7_put_the_white_bowl_to_the_right_of_the_plate
  original: "put the white bowl to the right of the plate"
  paraphrases:
    - {split: test, level: 1, text: "Put the white bowl on the right side of the plate."}
    - {split: dev, level: 1, text: "Place the white bowl just right of the plate."}
- suite: libero_90
  task: KITCHEN_SCENE8_put_the_right_moka_pot_on_the_stove
  original: "put the right moka pot on the stove"
  paraphrases:
    - {split: test, level: 1, text: "Put the moka pot on the right onto the stove."}
    - {split: dev, level: 2, text: "Place the rightmost moka pot on the stove, please."}
- suite: libero_90
  task: KITCHEN_SCENE8_turn_off_the_stove
  original: "turn off the stove"
  paraphrases:
    - {split: test, level: 1, text: "Switch the stove off."}
    - {split: dev, level: 2, text: "Please turn the stove off."}
- suite: libero_90
  task: KITCHEN_SCENE9_put_the_frying_pan_on_the_cabinet_shelf
  original: "put the frying pan on the cabinet shelf"
  paraphrases:
    - {split: dev, level: 1, text: "Place the frying pan on the shelf of the cabinet."}
    - {split: test, level: 1, text: "Put the pan onto the cabinet shelf."}
- suite: libero_90
  task: KITCHEN_SCENE9_put_the_frying_pan_on_top_of_the_cabinet
  original: "put the frying pan on top of the cabinet"
  paraphrases:
    - {split: test, level: 1, text: "Set the frying pan on top of the cabinet."}
    - {split: dev, level: 1, text: "Put the skillet up on the top of the cabinet."}
- suite: libero_90
  task: KITCHEN_SCENE9_put_the_frying_pan_under_the_cabinet_shelf
  original: "put the frying pan under the cabinet shelf"
  paraphrases:
    - {split: dev, level: 1, text: "Place the frying pan beneath the cabinet shelf."}
    - {split: test, level: 1, text: "Put the frying pan underneath the shelf of the cabinet."}
- suite: libero_90
  task: KITCHEN_SCENE9_put_the_white_bowl_on_top_of_the_cabinet
  original: "put the white bowl on top of the cabinet"
  paraphrases:
    - {split: test, level: 1, text: "Place the white bowl on top of the cabinet."}
    - {split: dev, level: 2, text: "Could you put the white bowl up on the cabinet?"}
- suite: libero_90
  task: KITCHEN_SCENE9_turn_on_the_stove
  original: "turn on the stove"
  paraphrases:
    - {split: test, level: 1, text: "Turn the stove on."}
    - {split: dev, level: 2, text: "Switch on the cooktop, please."}
- suite: libero_90
  task: KITCHEN_SCENE9_turn_on_the_stove_and_put_the_frying_pan_on_it
  original: "turn on the stove and put the frying pan on it"
  paraphrases:
    - {split: dev, level: 1, text: "Switch the stove on and put the frying pan on top of it."}
    - {split: test, level: 3, text: "After turning on the stove, place the frying pan on it."}
- suite: libero_90
  task: LIVING_ROOM_SCENE1_pick_up_the_alphabet_soup_and_put_it_in_the_basket
  original: "pick up the alphabet soup and put it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Pick the alphabet soup up and put it into the basket."}
    - {split: dev, level: 2, text: "Grab the can of alphabet soup and drop it in the basket."}
- suite: libero_90
  task: LIVING_ROOM_SCENE1_pick_up_the_cream_cheese_box_and_put_it_in_the_basket
  original: "pick up the cream cheese box and put it in the basket"
  paraphrases:
    - {split: dev, level: 1, text: "Take the cream cheese box and place it in the basket."}
    - {split: test, level: 1, text: "Put the box of cream cheese into the basket."}
- suite: libero_90
  task: LIVING_ROOM_SCENE1_pick_up_the_ketchup_and_put_it_in_the_basket
  original: "pick up the ketchup and put it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the ketchup and drop it into the basket."}
    - {split: dev, level: 2, text: "Could you put the ketchup in the basket?"}
- suite: libero_90
  task: LIVING_ROOM_SCENE1_pick_up_the_tomato_sauce_and_put_it_in_the_basket
  original: "pick up the tomato sauce and put it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Grab the tomato sauce and place it in the basket."}
    - {split: dev, level: 3, text: "The tomato sauce should be put in the basket."}
- suite: libero_90
  task: LIVING_ROOM_SCENE2_pick_up_the_alphabet_soup_and_put_it_in_the_basket
  original: "pick up the alphabet soup and put it in the basket"
  paraphrases:
    - {split: dev, level: 1, text: "Lift the alphabet soup and set it in the basket."}
    - {split: test, level: 2, text: "Please put the alphabet soup into the basket."}
- suite: libero_90
  task: LIVING_ROOM_SCENE2_pick_up_the_butter_and_put_it_in_the_basket
  original: "pick up the butter and put it in the basket"
  paraphrases:
    - {split: dev, level: 1, text: "Pick up the butter and place it inside the basket."}
    - {split: test, level: 2, text: "Put the butter in the basket, please."}
- suite: libero_90
  task: LIVING_ROOM_SCENE2_pick_up_the_milk_and_put_it_in_the_basket
  original: "pick up the milk and put it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Take the milk and put it in the basket."}
    - {split: dev, level: 2, text: "Could you pick up the milk carton and put it into the basket?"}
- suite: libero_90
  task: LIVING_ROOM_SCENE2_pick_up_the_orange_juice_and_put_it_in_the_basket
  original: "pick up the orange juice and put it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Grab the orange juice and put it in the basket."}
    - {split: dev, level: 1, text: "Place the carton of orange juice into the basket."}
- suite: libero_90
  task: LIVING_ROOM_SCENE2_pick_up_the_tomato_sauce_and_put_it_in_the_basket
  original: "pick up the tomato sauce and put it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the tomato sauce and drop it in the basket."}
    - {split: dev, level: 2, text: "I'd like you to put the tomato sauce in the basket."}
- suite: libero_90
  task: LIVING_ROOM_SCENE3_pick_up_the_alphabet_soup_and_put_it_in_the_tray
  original: "pick up the alphabet soup and put it in the tray"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the alphabet soup and place it on the tray."}
    - {split: dev, level: 1, text: "Put the alphabet soup into the tray."}
- suite: libero_90
  task: LIVING_ROOM_SCENE3_pick_up_the_butter_and_put_it_in_the_tray
  original: "pick up the butter and put it in the tray"
  paraphrases:
    - {split: test, level: 1, text: "Grab the butter and put it in the tray."}
    - {split: dev, level: 2, text: "Please move the butter into the tray."}
- suite: libero_90
  task: LIVING_ROOM_SCENE3_pick_up_the_cream_cheese_and_put_it_in_the_tray
  original: "pick up the cream cheese and put it in the tray"
  paraphrases:
    - {split: test, level: 1, text: "Take the cream cheese and set it in the tray."}
    - {split: dev, level: 2, text: "Could you pick the cream cheese up and put it in the tray?"}
- suite: libero_90
  task: LIVING_ROOM_SCENE3_pick_up_the_ketchup_and_put_it_in_the_tray
  original: "pick up the ketchup and put it in the tray"
  paraphrases:
    - {split: dev, level: 1, text: "Put the ketchup in the tray."}
    - {split: test, level: 1, text: "Pick up the ketchup bottle and place it inside the tray."}
- suite: libero_90
  task: LIVING_ROOM_SCENE3_pick_up_the_tomato_sauce_and_put_it_in_the_tray
  original: "pick up the tomato sauce and put it in the tray"
  paraphrases:
    - {split: test, level: 1, text: "Grab the tomato sauce and drop it into the tray."}
    - {split: dev, level: 3, text: "The tomato sauce goes in the tray."}
- suite: libero_90
  task: LIVING_ROOM_SCENE4_pick_up_the_black_bowl_on_the_left_and_put_it_in_the_tray
  original: "pick up the black bowl on the left and put it in the tray"
  paraphrases:
    - {split: dev, level: 1, text: "Pick up the left black bowl and put it in the tray."}
    - {split: test, level: 1, text: "Take the black bowl on the left side and place it into the tray."}
- suite: libero_90
  task: LIVING_ROOM_SCENE4_pick_up_the_chocolate_pudding_and_put_it_in_the_tray
  original: "pick up the chocolate pudding and put it in the tray"
  paraphrases:
    - {split: test, level: 1, text: "Put the chocolate pudding in the tray."}
    - {split: dev, level: 2, text: "Grab the pudding and place it inside the tray, please."}
- suite: libero_90
  task: LIVING_ROOM_SCENE4_pick_up_the_salad_dressing_and_put_it_in_the_tray
  original: "pick up the salad dressing and put it in the tray"
  paraphrases:
    - {split: dev, level: 1, text: "Pick the salad dressing up and put it into the tray."}
    - {split: test, level: 2, text: "Could you place the bottle of salad dressing in the tray?"}
- suite: libero_90
  task: LIVING_ROOM_SCENE4_stack_the_left_bowl_on_the_right_bowl_and_place_them_in_the_tray
  original: "stack the left bowl on the right bowl and place them in the tray"
  paraphrases:
    - {split: dev, level: 3, text: "Put the left bowl on top of the right bowl, then put both of them in the tray."}
    - {split: test, level: 3, text: "Stack the bowl on the left onto the bowl on the right and move the stack into the tray."}
- suite: libero_90
  task: LIVING_ROOM_SCENE4_stack_the_right_bowl_on_the_left_bowl_and_place_them_in_the_tray
  original: "stack the right bowl on the left bowl and place them in the tray"
  paraphrases:
    - {split: test, level: 3, text: "Stack the right bowl onto the left one and put them both in the tray."}
    - {split: dev, level: 3, text: "Place the bowl on the right on top of the left bowl, and then place the two bowls in the tray."}
- suite: libero_90
  task: LIVING_ROOM_SCENE5_put_the_red_mug_on_the_left_plate
  original: "put the red mug on the left plate"
  paraphrases:
    - {split: test, level: 1, text: "Put the red mug on the plate on the left."}
    - {split: dev, level: 1, text: "Place the red coffee mug onto the left plate."}
- suite: libero_90
  task: LIVING_ROOM_SCENE5_put_the_red_mug_on_the_right_plate
  original: "put the red mug on the right plate"
  paraphrases:
    - {split: test, level: 1, text: "Set the red mug on the right plate."}
    - {split: dev, level: 2, text: "Could you put the red mug onto the plate on the right?"}
- suite: libero_90
  task: LIVING_ROOM_SCENE5_put_the_white_mug_on_the_left_plate
  original: "put the white mug on the left plate"
  paraphrases:
    - {split: dev, level: 1, text: "Place the white mug on the left-hand plate."}
    - {split: test, level: 2, text: "Put the white mug onto the plate on the left, please."}
- suite: libero_90
  task: LIVING_ROOM_SCENE5_put_the_yellow_and_white_mug_on_the_right_plate
  original: "put the yellow and white mug on the right plate"
  paraphrases:
    - {split: dev, level: 1, text: "Put the yellow and white mug on the plate to the right."}
    - {split: test, level: 1, text: "Place the white and yellow mug onto the right plate."}
- suite: libero_90
  task: LIVING_ROOM_SCENE6_put_the_chocolate_pudding_to_the_left_of_the_plate
  original: "put the chocolate pudding to the left of the plate"
  paraphrases:
    - {split: test, level: 1, text: "Place the chocolate pudding on the left side of the plate."}
    - {split: dev, level: 1, text: "Put the chocolate pudding just left of the plate."}
- suite: libero_90
  task: LIVING_ROOM_SCENE6_put_the_chocolate_pudding_to_the_right_of_the_plate
  original: "put the chocolate pudding to the right of the plate"
  paraphrases:
    - {split: dev, level: 1, text: "Set the chocolate pudding down to the right of the plate."}
    - {split: test, level: 1, text: "Put the pudding on the right-hand side of the plate."}
- suite: libero_90
  task: LIVING_ROOM_SCENE6_put_the_red_mug_on_the_plate
  original: "put the red mug on the plate"
  paraphrases:
    - {split: dev, level: 1, text: "Place the red mug onto the plate."}
    - {split: test, level: 2, text: "Please set the red mug on the plate."}
- suite: libero_90
  task: LIVING_ROOM_SCENE6_put_the_white_mug_on_the_plate
  original: "put the white mug on the plate"
  paraphrases:
    - {split: test, level: 1, text: "Put the white mug onto the plate."}
    - {split: dev, level: 3, text: "The white mug should be placed on the plate."}
- suite: libero_90
  task: STUDY_SCENE1_pick_up_the_book_and_place_it_in_the_front_compartment_of_the_caddy
  original: "pick up the book and place it in the front compartment of the caddy"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the book and put it into the front compartment of the caddy."}
    - {split: dev, level: 2, text: "Take the book and place it in the caddy's front compartment."}
- suite: libero_90
  task: STUDY_SCENE1_pick_up_the_book_and_place_it_in_the_left_compartment_of_the_caddy
  original: "pick up the book and place it in the left compartment of the caddy"
  paraphrases:
    - {split: test, level: 1, text: "Grab the book and put it in the left compartment of the caddy."}
    - {split: dev, level: 1, text: "Place the book into the caddy's left compartment."}
- suite: libero_90
  task: STUDY_SCENE1_pick_up_the_book_and_place_it_in_the_right_compartment_of_the_caddy
  original: "pick up the book and place it in the right compartment of the caddy"
  paraphrases:
    - {split: test, level: 1, text: "Pick the book up and set it in the right compartment of the caddy."}
    - {split: dev, level: 2, text: "Could you put the book into the right compartment of the desk caddy?"}
- suite: libero_90
  task: STUDY_SCENE1_pick_up_the_yellow_and_white_mug_and_place_it_to_the_right_of_the_caddy
  original: "pick up the yellow and white mug and place it to the right of the caddy"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the yellow and white mug and put it on the right side of the caddy."}
    - {split: dev, level: 1, text: "Place the white and yellow mug to the right of the caddy."}
- suite: libero_90
  task: STUDY_SCENE2_pick_up_the_book_and_place_it_in_the_back_compartment_of_the_caddy
  original: "pick up the book and place it in the back compartment of the caddy"
  paraphrases:
    - {split: dev, level: 1, text: "Put the book in the back compartment of the caddy."}
    - {split: test, level: 1, text: "Take the book and put it into the rear compartment of the caddy."}
- suite: libero_90
  task: STUDY_SCENE2_pick_up_the_book_and_place_it_in_the_front_compartment_of_the_caddy
  original: "pick up the book and place it in the front compartment of the caddy"
  paraphrases:
    - {split: test, level: 2, text: "Pick up the book and place it into the caddy's front compartment."}
    - {split: dev, level: 2, text: "Please put the book in the front compartment of the caddy."}
- suite: libero_90
  task: STUDY_SCENE2_pick_up_the_book_and_place_it_in_the_left_compartment_of_the_caddy
  original: "pick up the book and place it in the left compartment of the caddy"
  paraphrases:
    - {split: dev, level: 2, text: "Grab the book and place it in the caddy's left compartment."}
    - {split: test, level: 1, text: "Put the book into the left compartment of the caddy."}
- suite: libero_90
  task: STUDY_SCENE2_pick_up_the_book_and_place_it_in_the_right_compartment_of_the_caddy
  original: "pick up the book and place it in the right compartment of the caddy"
  paraphrases:
    - {split: test, level: 1, text: "Lift the book and put it in the right compartment of the caddy."}
    - {split: dev, level: 3, text: "The book goes into the caddy's right compartment."}
- suite: libero_90
  task: STUDY_SCENE3_pick_up_the_book_and_place_it_in_the_front_compartment_of_the_caddy
  original: "pick up the book and place it in the front compartment of the caddy"
  paraphrases:
    - {split: test, level: 1, text: "Put the book into the front compartment of the caddy."}
    - {split: dev, level: 2, text: "Could you take the book and place it in the front compartment of the caddy?"}
- suite: libero_90
  task: STUDY_SCENE3_pick_up_the_book_and_place_it_in_the_left_compartment_of_the_caddy
  original: "pick up the book and place it in the left compartment of the caddy"
  paraphrases:
    - {split: dev, level: 1, text: "Pick up the book and slide it into the left compartment of the caddy."}
    - {split: test, level: 2, text: "Place the book in the caddy's left compartment, please."}
- suite: libero_90
  task: STUDY_SCENE3_pick_up_the_book_and_place_it_in_the_right_compartment_of_the_caddy
  original: "pick up the book and place it in the right compartment of the caddy"
  paraphrases:
    - {split: dev, level: 2, text: "Pick the book up and place it in the caddy's right compartment."}
    - {split: test, level: 1, text: "Put the book in the right compartment of the caddy."}
- suite: libero_90
  task: STUDY_SCENE3_pick_up_the_red_mug_and_place_it_to_the_right_of_the_caddy
  original: "pick up the red mug and place it to the right of the caddy"
  paraphrases:
    - {split: dev, level: 1, text: "Take the red mug and put it to the right of the caddy."}
    - {split: test, level: 1, text: "Place the red mug on the right side of the caddy."}
- suite: libero_90
  task: STUDY_SCENE3_pick_up_the_white_mug_and_place_it_to_the_right_of_the_caddy
  original: "pick up the white mug and place it to the right of the caddy"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the white mug and set it down to the right of the caddy."}
    - {split: dev, level: 2, text: "Could you put the white mug just right of the caddy?"}
- suite: libero_90
  task: STUDY_SCENE4_pick_up_the_book_in_the_middle_and_place_it_on_the_cabinet_shelf
  original: "pick up the book in the middle and place it on the cabinet shelf"
  paraphrases:
    - {split: dev, level: 1, text: "Pick up the middle book and put it on the cabinet shelf."}
    - {split: test, level: 1, text: "Take the book in the center and place it onto the shelf of the cabinet."}
- suite: libero_90
  task: STUDY_SCENE4_pick_up_the_book_on_the_left_and_place_it_on_top_of_the_shelf
  original: "pick up the book on the left and place it on top of the shelf"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the left book and put it on top of the shelf."}
    - {split: dev, level: 1, text: "Grab the book on the left and set it on the top of the shelf."}
- suite: libero_90
  task: STUDY_SCENE4_pick_up_the_book_on_the_right_and_place_it_on_the_cabinet_shelf
  original: "pick up the book on the right and place it on the cabinet shelf"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the right book and place it on the cabinet shelf."}
    - {split: dev, level: 1, text: "Take the book on the right and put it onto the shelf of the cabinet."}
- suite: libero_90
  task: STUDY_SCENE4_pick_up_the_book_on_the_right_and_place_it_under_the_cabinet_shelf
  original: "pick up the book on the right and place it under the cabinet shelf"
  paraphrases:
    - {split: dev, level: 1, text: "Pick up the book on the right and put it beneath the cabinet shelf."}
    - {split: test, level: 1, text: "Take the right book and place it underneath the cabinet shelf."}
- suite: libero_spatial
  task: pick_up_the_black_bowl_between_the_plate_and_the_ramekin_and_place_it_on_the_plate
  original: "pick up the black bowl between the plate and the ramekin and place it on the plate"
  paraphrases:
    - {split: dev, level: 1, text: "Pick up the black bowl that sits between the plate and the ramekin and put it on the plate."}
    - {split: test, level: 1, text: "Take the black bowl between the ramekin and the plate and place it onto the plate."}
- suite: libero_spatial
  task: pick_up_the_black_bowl_next_to_the_ramekin_and_place_it_on_the_plate
  original: "pick up the black bowl next to the ramekin and place it on the plate"
  paraphrases:
    - {split: dev, level: 1, text: "Grab the black bowl beside the ramekin and put it on the plate."}
    - {split: test, level: 1, text: "Pick up the black bowl that is next to the ramekin and set it on the plate."}
- suite: libero_spatial
  task: pick_up_the_black_bowl_from_table_center_and_place_it_on_the_plate
  original: "pick up the black bowl from table center and place it on the plate"
  paraphrases:
    - {split: dev, level: 1, text: "Pick up the black bowl in the center of the table and place it on the plate."}
    - {split: test, level: 1, text: "Take the black bowl from the middle of the table and put it onto the plate."}
- suite: libero_spatial
  task: pick_up_the_black_bowl_on_the_cookie_box_and_place_it_on_the_plate
  original: "pick up the black bowl on the cookie box and place it on the plate"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the black bowl sitting on the cookie box and put it on the plate."}
    - {split: dev, level: 2, text: "Take the black bowl off the cookie box and place it on the plate."}
- suite: libero_spatial
  task: pick_up_the_black_bowl_in_the_top_drawer_of_the_wooden_cabinet_and_place_it_on_the_plate
  original: "pick up the black bowl in the top drawer of the wooden cabinet and place it on the plate"
  paraphrases:
    - {split: dev, level: 2, text: "Take the black bowl out of the top drawer of the wooden cabinet and put it on the plate."}
    - {split: test, level: 2, text: "Pick up the black bowl from the wooden cabinet's top drawer and place it on the plate."}
- suite: libero_spatial
  task: pick_up_the_black_bowl_on_the_ramekin_and_place_it_on_the_plate
  original: "pick up the black bowl on the ramekin and place it on the plate"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the black bowl resting on the ramekin and place it onto the plate."}
    - {split: dev, level: 2, text: "Lift the black bowl off the ramekin and put it on the plate."}
- suite: libero_spatial
  task: pick_up_the_black_bowl_next_to_the_cookie_box_and_place_it_on_the_plate
  original: "pick up the black bowl next to the cookie box and place it on the plate"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the black bowl beside the cookie box and place it on the plate."}
    - {split: dev, level: 1, text: "Grab the black bowl that's next to the cookie box and put it onto the plate."}
- suite: libero_spatial
  task: pick_up_the_black_bowl_on_the_stove_and_place_it_on_the_plate
  original: "pick up the black bowl on the stove and place it on the plate"
  paraphrases:
    - {split: test, level: 2, text: "Take the black bowl off the stove and place it on the plate."}
    - {split: dev, level: 1, text: "Pick up the black bowl that is on the stove and put it on the plate."}
- suite: libero_spatial
  task: pick_up_the_black_bowl_next_to_the_plate_and_place_it_on_the_plate
  original: "pick up the black bowl next to the plate and place it on the plate"
  paraphrases:
    - {split: dev, level: 1, text: "Pick up the black bowl beside the plate and put it on the plate."}
    - {split: test, level: 1, text: "Grab the black bowl next to the plate and place it onto the plate."}
- suite: libero_spatial
  task: pick_up_the_black_bowl_on_the_wooden_cabinet_and_place_it_on_the_plate
  original: "pick up the black bowl on the wooden cabinet and place it on the plate"
  paraphrases:
    - {split: dev, level: 1, text: "Pick up the black bowl on top of the wooden cabinet and place it on the plate."}
    - {split: test, level: 2, text: "Take the black bowl off the wooden cabinet and put it onto the plate."}
- suite: libero_object
  task: pick_up_the_alphabet_soup_and_place_it_in_the_basket
  original: "pick up the alphabet soup and place it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Pick the alphabet soup up and place it into the basket."}
    - {split: dev, level: 2, text: "Put the alphabet soup in the basket, please."}
- suite: libero_object
  task: pick_up_the_cream_cheese_and_place_it_in_the_basket
  original: "pick up the cream cheese and place it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Grab the cream cheese and put it into the basket."}
    - {split: dev, level: 2, text: "Could you place the cream cheese in the basket?"}
- suite: libero_object
  task: pick_up_the_salad_dressing_and_place_it_in_the_basket
  original: "pick up the salad dressing and place it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Take the salad dressing and drop it into the basket."}
    - {split: dev, level: 1, text: "Pick up the bottle of salad dressing and place it in the basket."}
- suite: libero_object
  task: pick_up_the_bbq_sauce_and_place_it_in_the_basket
  original: "pick up the bbq sauce and place it in the basket"
  paraphrases:
    - {split: dev, level: 1, text: "Pick up the barbecue sauce and put it in the basket."}
    - {split: test, level: 1, text: "Place the BBQ sauce into the basket."}
- suite: libero_object
  task: pick_up_the_ketchup_and_place_it_in_the_basket
  original: "pick up the ketchup and place it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Grab the ketchup and place it inside the basket."}
    - {split: dev, level: 3, text: "The ketchup should go into the basket."}
- suite: libero_object
  task: pick_up_the_tomato_sauce_and_place_it_in_the_basket
  original: "pick up the tomato sauce and place it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Pick up the tomato sauce and drop it in the basket."}
    - {split: dev, level: 2, text: "Please put the tomato sauce into the basket."}
- suite: libero_object
  task: pick_up_the_butter_and_place_it_in_the_basket
  original: "pick up the butter and place it in the basket"
  paraphrases:
    - {split: dev, level: 1, text: "Take the butter and put it in the basket."}
    - {split: test, level: 2, text: "Would you place the butter into the basket?"}
- suite: libero_object
  task: pick_up_the_milk_and_place_it_in_the_basket
  original: "pick up the milk and place it in the basket"
  paraphrases:
    - {split: dev, level: 1, text: "Pick up the milk and put it inside the basket."}
    - {split: test, level: 2, text: "Put the carton of milk in the basket, please."}
- suite: libero_object
  task: pick_up_the_chocolate_pudding_and_place_it_in_the_basket
  original: "pick up the chocolate pudding and place it in the basket"
  paraphrases:
    - {split: dev, level: 1, text: "Grab the chocolate pudding and place it into the basket."}
    - {split: test, level: 2, text: "Could you pick up the pudding and put it in the basket?"}
- suite: libero_object
  task: pick_up_the_orange_juice_and_place_it_in_the_basket
  original: "pick up the orange juice and place it in the basket"
  paraphrases:
    - {split: test, level: 1, text: "Take the orange juice and place it in the basket."}
    - {split: dev, level: 1, text: "Pick up the orange juice carton and drop it into the basket."}
- suite: roboharness_lh
  task: lh01_drawer_bowls
  original: "Open the top drawer of the cabinet, place the middle bowl inside it, and place the remaining bowls on the plate."
  paraphrases:
    - {split: test, level: 3, text: "First open the cabinet's top drawer, then put the middle bowl in it, and then put the other bowls on the plate."}
    - {split: dev, level: 3, text: "Please pull open the top drawer of the cabinet, put the bowl in the middle into the drawer, and set the other two bowls on the plate."}
    - {split: test, level: 3, text: "Open the top drawer of the cupboard and place the center bowl inside; the remaining bowls go on the plate."}
    - {split: dev, level: 2, text: "Could you open the top drawer of the cabinet, put the middle bowl into it, and then put the rest of the bowls on the plate?"}
- suite: roboharness_lh
  task: lh02_pan_stove
  original: "Place the butter and chocolate pudding in the pan, turn on the stove, and finally place the pan on the stove."
  paraphrases:
    - {split: dev, level: 2, text: "Put the butter and the chocolate pudding into the frying pan, switch on the stove, and lastly set the pan on the stove."}
    - {split: test, level: 3, text: "First place the butter and the pudding in the pan, then turn the stove on, and finally put the pan on the stove."}
    - {split: dev, level: 3, text: "Put both the butter and the chocolate pudding in the skillet; after that, turn on the stove and put the skillet on it."}
    - {split: test, level: 2, text: "Please put the butter and chocolate pudding in the pan, then turn on the stove, then move the pan onto the stove."}
- suite: roboharness_lh
  task: lh03_stack_ramekin
  original: "Stack the bowl on the cabinet onto the ramekin, place the bowl on the stove onto the plate, and place the cookies on the cabinet."
  paraphrases:
    - {split: test, level: 3, text: "Take the bowl that is on the cabinet and stack it on the ramekin, put the bowl that is on the stove on the plate, and put the cookies on the cabinet."}
    - {split: dev, level: 3, text: "Move the bowl from the cabinet onto the ramekin, then the bowl from the stove onto the plate, and finally put the cookie box on the cabinet."}
    - {split: dev, level: 2, text: "Stack the bowl sitting on top of the cabinet onto the ramekin, place the bowl on the stove on the plate, and set the cookies on the cabinet."}
    - {split: test, level: 3, text: "Please put the bowl on the cabinet on top of the ramekin, the bowl on the stove onto the plate, and the box of cookies on top of the cabinet."}
- suite: roboharness_lh
  task: lh04_microwave_bowls
  original: "Place both bowls on the microwave and close the microwave."
  paraphrases:
    - {split: dev, level: 3, text: "Put the two bowls on top of the microwave and then shut it."}
    - {split: test, level: 2, text: "Place both of the bowls onto the microwave, then close the microwave door."}
    - {split: dev, level: 3, text: "Close the microwave after placing both bowls on it."}
    - {split: test, level: 2, text: "Could you put both bowls on the microwave and close it?"}
- suite: roboharness_lh
  task: lh05_drawer_ketchup
  original: "Place the bowl in the top drawer, close the drawer, and place the ketchup on the plate."
  paraphrases:
    - {split: dev, level: 2, text: "Put the bowl into the top drawer, shut the drawer, and then put the ketchup on the plate."}
    - {split: test, level: 3, text: "First place the bowl in the top drawer and close it, then set the ketchup on the plate."}
    - {split: dev, level: 2, text: "Please put the bowl inside the top drawer, close that drawer, and place the ketchup bottle on the plate."}
    - {split: test, level: 3, text: "The bowl goes in the top drawer; close the drawer, then put the ketchup on the plate."}
- suite: roboharness_lh
  task: lh06_open_drawer_retrieve
  original: "Place the ramekin on the stove, retrieve the Akita black bowl from the open top drawer of the wooden cabinet and place it on the plate, and place the cookies in the open drawer."
  paraphrases:
    - {split: test, level: 3, text: "Put the ramekin on the stove, take the black bowl out of the open top drawer of the wooden cabinet and put it on the plate, then put the cookies into the open drawer."}
    - {split: dev, level: 3, text: "Place the ramekin on the stove; get the Akita black bowl from the cabinet's open top drawer and set it on the plate; finally put the cookie box in the open drawer."}
    - {split: test, level: 3, text: "First put the ramekin onto the stove, then retrieve the black bowl from the open top drawer and place it on the plate, and lastly place the cookies inside the open drawer."}
    - {split: dev, level: 2, text: "Please place the ramekin on the stove, grab the Akita black bowl from the open top drawer of the wooden cabinet, put it on the plate, and put the cookies in the drawer."}
- suite: roboharness_lh
  task: lh07_stove_bowl_wine
  original: "Place the bowl on the stove, turn on the stove, place the cream cheese on the bowl, and place the wine on the rack."
  paraphrases:
    - {split: test, level: 2, text: "Put the bowl on the stove, switch the stove on, set the cream cheese on the bowl, and put the wine bottle on the rack."}
    - {split: dev, level: 3, text: "First place the bowl on the stove, then turn the stove on, then put the cream cheese on top of the bowl, and finally put the wine on the wine rack."}
    - {split: test, level: 3, text: "Place the bowl onto the stove and turn the stove on; then put the cream cheese onto the bowl and the bottle of wine onto the rack."}
    - {split: dev, level: 2, text: "Please put the bowl on the stove, turn on the stove, place the cream cheese in the bowl, and place the wine on the rack."}
- suite: roboharness_lh
  task: lh08_tray_collect
  original: "Collect the cookies, alphabet soup, cream cheese, and butter, and place them in the tray."
  paraphrases:
    - {split: dev, level: 2, text: "Gather the cookies, the alphabet soup, the cream cheese and the butter, and put them all in the tray."}
    - {split: test, level: 1, text: "Put the cookies, alphabet soup, cream cheese, and butter into the tray."}
    - {split: dev, level: 3, text: "Pick up the cookie box, the alphabet soup, the cream cheese, and the butter and place each of them in the tray."}
    - {split: test, level: 3, text: "Please collect the butter, cream cheese, alphabet soup and cookies and put them in the tray."}
- suite: roboharness_lh
  task: lh09_side_center_bowls
  original: "Place the side bowl on the cabinet, the center bowl on the plate, and the ramekin on the stove."
  paraphrases:
    - {split: dev, level: 2, text: "Put the bowl at the side on the cabinet, the bowl in the center on the plate, and the ramekin on the stove."}
    - {split: test, level: 3, text: "Place the side bowl on top of the cabinet, then the middle bowl on the plate, and finally the ramekin on the stove."}
    - {split: dev, level: 3, text: "The side bowl goes on the cabinet, the center bowl on the plate, and the ramekin on the stove."}
    - {split: test, level: 2, text: "Please put the side bowl onto the cabinet, put the centre bowl onto the plate and put the ramekin onto the stove."}
- suite: roboharness_lh
  task: lh10_swap_bowl_popcorn
  original: "Switch the position of the left bowl and popcorn, and collect the other bowl on the cabinet."
  paraphrases:
    - {split: dev, level: 2, text: "Swap the positions of the left bowl and the popcorn, then put the other bowl on the cabinet."}
    - {split: dev, level: 3, text: "Exchange the places of the popcorn and the left bowl, and move the other bowl onto the cabinet."}
    - {split: test, level: 3, text: "Switch the left bowl and the popcorn around, and collect the remaining bowl on top of the cabinet."}
    - {split: test, level: 2, text: "Please swap the left bowl with the popcorn and then put the other bowl on the cabinet."}
