# expect-line: 3 ; expect-file: parts/seven_numbers.tum ; expect-message: expected 8 numbers ; a TUM line without qw (the error is in the trajectory file)
scene: tagroom
path:
  type: tum
  file: parts/seven_numbers.tum
