run:
  until_time: -1
