# expect-line: 5 ; expect-message: must increase ; a TUM trajectory whose third timestamp repeats the second
scene: tagroom
path:
  type: tum
  file: parts/repeated_timestamp.tum
