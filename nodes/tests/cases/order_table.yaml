# Orders as customers write them, with the counts the rule parser must read
# ([hamburger, iced_coffee, hot_coffee, medicine]), by group (tests/order_table.rs;
# the generated counts 1..=20 are made there). A case is named `group: text`.
# Orders whose words carry no order (distractors) read right but are rightly
# not complete: `distracted`.

multipliers and number phrases:
  - ["a couple of burgers", [2, 0, 0, 0]]
  - ["a pair of iced lattes", [0, 2, 0, 0]]
  - ["a dozen painkillers", [0, 0, 0, 12]]
  - ["half a dozen burgers", [6, 0, 0, 0]]
  - ["twenty one burgers", [20, 0, 0, 0]]
  - ["twenty-two hot coffees", [0, 0, 20, 0]]
  - ["an espresso and a cappuccino", [0, 0, 2, 0]]

repeated mentions add up:
  - ["1 hamburger and 2 more hamburgers", [3, 0, 0, 0]]
  - ["a burger and another burger", [2, 0, 0, 0]]
  - ["a burger, a burger and a burger", [3, 0, 0, 0]]

qualifiers that refer back to the coffee:
  - ["two coffees, hot ones, and one iced", [0, 1, 2, 0]]
  - ["an iced coffee and a hot one", [0, 1, 1, 0]]
  - ["two coffees, iced ones", [0, 2, 0, 0]]
  - ["one coffee, iced, and a burger", [1, 1, 0, 0]]
  - ["a latte and two iced ones", [0, 2, 1, 0]]

negations:
  - ["I don't want medicine, just 3 hamburgers", [3, 0, 0, 0]]
  - ["3 hamburgers, no medicine", [3, 0, 0, 0]]
  - ["two burgers but not the coffee", [2, 0, 0, 0]]
  - ["I do not want any coffee, only a burger", [1, 0, 0, 0]]
  - ["two lattes without medicine", [0, 0, 2, 0]]
  - ["no hamburgers, two iced coffees", [0, 2, 0, 0]]
  - ["a burger instead of a coffee", [1, 0, 0, 0]]
  - ["zero burgers and 4 meds", [0, 0, 0, 4]]

postfix counts and list formats:
  - ["burgers x3, meds x2", [3, 0, 0, 2]]
  - ["hamburger: 2, iced coffee: 1", [2, 1, 0, 0]]
  - ["Two hamburgers. Three iced coffees. One aspirin.", [2, 3, 0, 1]]
  - ["5 x burger; 1 x first aid kit", [5, 0, 0, 1]]

synonyms:
  - ["a cheese burger and a cold brew", [1, 1, 0, 0]]
  - ["two frappes and an americano", [0, 2, 1, 0]]
  - ["three mochas and a medication", [0, 0, 3, 1]]
  - ["an emergency medicine and two tablets", [0, 0, 0, 3]]
  - ["a chilled latte and a warm latte", [0, 1, 1, 0]]

distractors around a clear order:
  - ["3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine, have a nice day", [3, 2, 3, 1]]
  - ["3 hamburgers for my kids and 1 medicine for grandma", [3, 0, 0, 1]]
  - ["I need 2 burgers and my friend needs 1 medicine", [2, 0, 0, 1]]
  - ["Hello robot, could you please bring me 2 hot coffees? Thank you so much!", [0, 0, 2, 0]]

typos:
  - ["2 hamburgrs", [2, 0, 0, 0]]
  - ["three burgres", [3, 0, 0, 0]]
  - ["a cofee", [0, 0, 1, 0]]
  - ["two capuccinos and an expresso", [0, 0, 3, 0]]
  - ["one medecine", [0, 0, 0, 1]]
  - ["3 hamburguers and two ice cofees", [3, 2, 0, 0]]
  - ["an asprin", [0, 0, 0, 1]]

distracted:
  - "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine, have a nice day"
  - "3 hamburgers for my kids and 1 medicine for grandma"
  - "I need 2 burgers and my friend needs 1 medicine"
  - "Hello robot, could you please bring me 2 hot coffees? Thank you so much!"

# Texts that name nothing to fetch: no order, whatever the model says.
no_order:
  - no hamburgers
  - no medicine please
  - I don't want any coffee
  - two whoppers
  - a table for two
  - a toffee
  - "nothing today, thanks"

# Ordinary words near item words, and short words: not items (no typo
# correction either).
not_items: [a table, copper, later, a toffee, pull, a burner phone]
