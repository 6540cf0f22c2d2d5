"""What goes to other avatar programs: BVH files for Blender and other tools
(``bvh``), and the live VMC stream over OSC/UDP (``vmc``). The bone rotations come
from :mod:`mocap.puppet`.
"""
