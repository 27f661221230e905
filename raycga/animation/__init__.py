"""Motion (§2-§3): pose interpolation by bivectors (:mod:`.motion`), mesh
deformation by key rotors (:mod:`.deform`), and camera trajectories rendered
with their ground-truth poses (:mod:`.trajectory`, which needs Mitsuba)."""
