# The built-in rule parser on order text (tests/order_parse.rs): groups of
# `[text, [hamburger, iced_coffee, hot_coffee, medicine]]`; a case is named
# `group: text`. `empty`: texts that name nothing (an error).

the paper's example:
  - [bring two hamburgers and one emergency medicine, [2, 0, 0, 1]]

the original example order:
  - ["3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine", [3, 2, 3, 1]]

hamburger synonyms:
  - [a burger, [1, 0, 0, 0]]
  - [one hamburger, [1, 0, 0, 0]]
  - [1 cheeseburger, [1, 0, 0, 0]]
  - [an hamburger, [1, 0, 0, 0]]
  - [Burger please, [1, 0, 0, 0]]
  - [two burgers, [2, 0, 0, 0]]
  - [3 cheeseburgers, [3, 0, 0, 0]]

coffee is hot unless iced or cold:
  - [an americano, [0, 0, 1, 0]]
  - [a coffee, [0, 0, 1, 0]]
  - [one latte, [0, 0, 1, 0]]
  - [a hot coffee, [0, 0, 1, 0]]
  - [1 espresso, [0, 0, 1, 0]]
  - [an iced americano, [0, 1, 0, 0]]
  - [one iced coffee, [0, 1, 0, 0]]
  - [a cold coffee, [0, 1, 0, 0]]
  - [1 ice latte, [0, 1, 0, 0]]
  - [a cold brew, [0, 1, 0, 0]]
  - [one iced latte, [0, 1, 0, 0]]
  - [two cups of iced coffee, [0, 2, 0, 0]]
  - [a cup of hot coffee, [0, 0, 1, 0]]
  - [one hot coffee and two iced coffees, [0, 2, 1, 0]]

medicine synonyms:
  - [meds, [0, 0, 0, 1]]
  - [some medicine, [0, 0, 0, 1]]
  - [one medication, [0, 0, 0, 1]]
  - [pills, [0, 0, 0, 1]]
  - [a first aid kit, [0, 0, 0, 1]]
  - [first-aid, [0, 0, 0, 1]]
  - [emergency medicine, [0, 0, 0, 1]]
  - [a painkiller, [0, 0, 0, 1]]
  - [an aspirin, [0, 0, 0, 1]]
  - [two first aid kits, [0, 0, 0, 2]]
  - [3 meds, [0, 0, 0, 3]]

number phrases:
  - [a couple of burgers, [2, 0, 0, 0]]
  - [a pair of lattes, [0, 0, 2, 0]]
  - [a dozen meds, [0, 0, 0, 12]]
  - [zero burgers and one latte, [0, 0, 1, 0]]

postfix counts:
  - ["hamburger: 3, medicine: 1", [3, 0, 0, 1]]
  - [meds x2, [0, 0, 0, 2]]
  # A number that begins the next mention is not a postfix count.
  - [a burger 2 lattes, [1, 0, 2, 0]]

repeated mentions add up:
  - [two burgers and another burger, [3, 0, 0, 0]]
  - ["a latte, an iced coffee, one more latte and 2 meds, plus a burger and meds", [1, 1, 2, 3]]

everyday phrasings:
  - ["Could you get me 2 iced americanos, a hot latte and some painkillers?", [0, 2, 1, 1]]
  - [I'd like three cheeseburgers., [3, 0, 0, 0]]
  - [bring 2x burger, [2, 0, 0, 0]]
  - [two cold coffees, [0, 2, 0, 0]]
  - ["burgers: 2; iced coffee: 1", [2, 1, 0, 0]]
  - [HAMBURGER AND MEDS, [1, 0, 0, 1]]

empty: ["", "   ", hello robot, zero burgers, no meds please, two pizzas]
