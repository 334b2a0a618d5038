# Robustness variant: the paper scenario rotated 90 deg CCW about the area centre (50, 0):
# the mean flow runs towards +y (north), source and home rotated with it. Nothing in the
# behaviors may assume a +x flow, so the results should match `paper`.
flow: {mean: [0.0, 2.0]}   # chosen: paper's 2 m/s, towards +y
source: [50.0, -30.0]      # chosen: paper's (20, 0) rotated about (50, 0)
home: [80.0, 30.0]         # chosen: paper's (80, -30) rotated about (50, 0)
