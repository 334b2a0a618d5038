# Robustness variant: mean flow towards the south-east (-45 deg), source up-flow in the
# north-west, home down-flow in the south-east.
flow: {mean: [1.4142, -1.4142]}  # chosen: 2 m/s towards -45 deg
source: [20.0, 30.0]             # chosen: up-flow corner region
home: [80.0, -20.0]              # chosen: down-flow, ~78 m from the source
