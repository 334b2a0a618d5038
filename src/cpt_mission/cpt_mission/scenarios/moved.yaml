# Robustness variant: another source and home (same flow as `paper`): the source off the
# area's centre line and the home up-flow-side of the area's other half.
source: [35.0, 25.0]       # chosen: 15 m further down-flow and 25 m cross-flow from the paper's source
home: [90.0, -45.0]        # chosen: the far down-flow corner, 55 m down-flow and 70 m cross-flow of the source
