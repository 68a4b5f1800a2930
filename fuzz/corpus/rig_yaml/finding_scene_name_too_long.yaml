# expect-line: 7 ; ef ; a pose that scWles x by 2
scene: tagršššššššššššššššššššššššššššššššBBBBBBBDBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBB-BBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBB-BBBBBBBBBBBBBBBBBBBBBBBBšššššššššššššššššššššššššššššššššššššššššš......$...........šššššššššššššššššššššššššššššššššššššššššššš......$..........oom
path:
  type: poses
  poses:
    - targešššššššššššššššššššššššššššššššššššBBBBBBBDBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBB-BBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBBB-BBBBBBBBBBBBBBBBBBBBBBBBšššššššššššššššššššššššššššššššššššššššššš......$...........šššššššššššššššššššššššššššššššššššššššššššš......$.........................