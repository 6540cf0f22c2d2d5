"""A frame set's view records to 3D (the paper's 3DPM), one module a step: view
selection and the paper's hand rule (``selection``), triangulation by consensus over
the views that agree (``consensus``), candidate points from every view
(``candidates``), the visual hull's trunk and facing (``hull``), shoulders, hips and
head (``trunk``), hands (``hands``), feet and knees (``legs``), and the elbow and knee
search on a circle checked against the silhouettes (``limbs``, eqs. 4-5), and the
left/right identity of the hands and feet checked against the body (``identity``).

These are pure functions (``identity``'s frame counter a thin tracker);
:class:`mocap.engine.Engine` calls them in order.
"""
