# Verdict of the fuzzy colour Source-Verification (Li et al. Sec. V) on one camera image.
# header: copied from the image (stamp, camera frame).
std_msgs/Header header
# True when the source pattern colour was found as a blob large enough to count.
bool verified
# Confidence in [0, 1] of the verdict (defuzzified membership of the matched blob).
float64 confidence
# Fraction of image pixels classified Matched, in [0, 1].
float64 matched_fraction
# Pattern colour that was matched, 8-bit R, G, B.
uint8[3] pattern_rgb
# Largest matched blob: area in pixels and centroid in pixel coordinates (u right, v down).
uint32 blob_area_px
float64 blob_u
float64 blob_v
