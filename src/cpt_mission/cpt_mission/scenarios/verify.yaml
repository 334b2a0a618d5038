# The paper scenario with Source-Verification (Sec. V): after declaring, the vehicle visits the
# declared point, the camera takes a picture, the fuzzy segmentation gives the verdict
# (mission JSON `verified`), then the vehicle goes home.
mission:
  visit_declared: true  # chosen: visit the declared point before going home
