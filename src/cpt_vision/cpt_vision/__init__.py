"""Source-Verification of cpt: fuzzy colour segmentation of camera images."""

__version__ = "0.1.0"
