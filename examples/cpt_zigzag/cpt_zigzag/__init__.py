"""cpt-zigzag: an example cpt layer plugin (the layer and strategy ``zigzag``; ``cpt_zigzag.core``)."""
