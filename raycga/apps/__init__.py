"""The applications on top: the command line (:mod:`.cli`), ``make demo``
(:mod:`.demo`) and the mesh-deformation demo (:mod:`.deform_demo`)."""
