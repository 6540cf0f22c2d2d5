"""Everything a person touches (imports ``physics`` and ``mocap``): the command line
(``cli``, one module a subcommand in ``commands``), the virtual studio (``studio``),
live capture and the 15 fps loop (``live``), rendering and the window (``render``),
take directories (``take``) and running the engine over one (``tracking``), and what
goes to other avatar programs (``export``: BVH, VMC).
"""
