"""The Mitsuba layer: rig builders, scene reading (scene -> camera model),
rendering, output files and per-pixel ground truth.  The only layer (with the
applications above it) that imports Mitsuba and Dr.Jit."""
