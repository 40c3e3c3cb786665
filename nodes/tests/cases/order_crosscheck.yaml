# The rule parser's completeness judgement and the cross-check of a model's
# order counts against the text (tests/order_crosscheck.rs). Counts are
# [hamburger, iced_coffee, hot_coffee, medicine].

# Orders the rule parser understands word for word, with their counts: judged
# complete, every count certain, and no other model answer is ever taken.
complete:
  - {name: the original example, text: "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine", counts: [3, 2, 3, 1]}
  - {name: the paper's example, text: bring two hamburgers and one emergency medicine, counts: [2, 0, 0, 1]}
  - {name: burgers and a medicine, text: two burgers and a medicine please, counts: [2, 0, 0, 1]}
  - {name: synonyms with articles, text: a cheeseburger and a latte, counts: [1, 0, 1, 0]}
  - {name: a question, text: Could you get me three cold brews?, counts: [0, 3, 0, 0]}
  - {name: three synonyms, text: "one iced latte, two espressos and a first aid kit", counts: [0, 1, 2, 1]}
  - {name: postfix counts, text: "hamburger: 3, medicine x2", counts: [3, 0, 0, 2]}
  - {name: a dozen, text: a dozen burgers, counts: [12, 0, 0, 0]}
  - {name: a couple and some, text: a couple of cappuccinos and some painkillers, counts: [0, 0, 2, 1]}
  - {name: clamped to twenty, text: twenty one burgers, counts: [20, 0, 0, 0]}
  - {name: no burgers, text: I would like 4 hot coffees and no burgers, counts: [0, 0, 4, 0]}
  - {name: greeting and thanks, text: "Hi robot! Please fetch me 2 iced coffee, thanks", counts: [0, 2, 0, 0]}
  - {name: x counts, text: "5 x burger; 1 x aspirin", counts: [5, 0, 0, 1]}
  - {name: another, text: a burger and another burger, counts: [2, 0, 0, 0]}
  - {name: one word, text: pills, counts: [0, 0, 0, 1]}
  # Negations that reach an item are understood: that item is 0.
  - {name: not the coffee, text: two burgers but not the coffee, counts: [2, 0, 0, 0]}
  - {name: don't want coffee, text: "I don't want coffee, just a burger", counts: [1, 0, 0, 0]}

# Orders with words the parser does not understand (distractors, negations,
# dangling quantities): never complete. `dangling`: the quantities left
# without an item, where checked.
incomplete:
  - {name: a friend's burger, text: "my friend already has a burger, I need two lattes"}
  - {name: a choice of counts, text: 2 or 3 burgers, dangling: ["2"]}
  - {name: count after a separator, text: "burgers, three of them", dangling: [three]}
  - {name: those, text: three of those burgers}
  - {name: a correction, text: "a burger, no wait, two burgers"}
  - {name: an unknown item, text: two whoppers and a medicine}
  - {name: a distractor tail, text: "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine, have a nice day"}
  - {name: one for my wife, text: one burger for me and one for my wife}

# Model answers tried against every complete order: each one that differs
# from the text's counts is overruled. (The answers a 270M model gave in
# practice, and others.)
wrong_answers: [[1, 1, 1, 1], [1, 3, 2, 4], [0, 0, 0, 1], [20, 20, 20, 20], [3, 0, 0, 0]]

# The model fills gaps only where the text supports it: (text, model answer,
# expected order, expected source: llm, rule or rule+llm).
gaps:
  - name: the quantity the rules lost to "those" is near
    text: three of those burgers
    model: [3, 0, 0, 0]
    want: [3, 0, 0, 0]
    source: llm
  - name: a number that appears nowhere is not taken
    text: three of those burgers
    model: [7, 0, 0, 0]
    want: [1, 0, 0, 0]
    source: rule
  - name: an item the text never names is not taken
    text: three of those burgers
    model: [3, 0, 0, 2]
    want: [3, 0, 0, 0]
    source: rule+llm
  - name: a negation near the coffee lets the model drop it
    text: two burgers but not the coffee
    model: [2, 0, 0, 0]
    want: [2, 0, 0, 0]
    source: llm
  - name: a dangling quantity in a clause about the burgers
    text: "burgers, three of them"
    model: [3, 0, 0, 0]
    want: [3, 0, 0, 0]
    source: llm
  - name: the certain clause stays certain beside an unclear one
    text: "my friend already has a burger, I need two lattes"
    model: [0, 0, 1, 0]
    want: [1, 0, 2, 0]
    source: rule
  - name: "Gemma's 1/1/1/1 on the default order with a distractor tail: every count sits in a clear clause, so none is taken"
    text: "3 hamburgers, 2 iced coffees, 3 hot coffees and 1 medicine, have a nice day"
    model: [1, 1, 1, 1]
    want: [3, 2, 3, 1]
    source: rule
  - name: "unknown item names: nothing the text names, nothing taken"
    text: two whoppers and a medicine
    model: [2, 0, 0, 1]
    want: [0, 0, 0, 1]
    source: rule
