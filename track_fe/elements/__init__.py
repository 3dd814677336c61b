"""Room 2, elements (paper section 2.2): the finite elements of the track as pure functions on arrays.

:mod:`~track_fe.elements.matrices` (3D Euler-Bernoulli beam and 6-DOF spring-damper matrices, Rayleigh damping)
and :mod:`~track_fe.elements.shape` (the beam shape functions: section state from nodal DOFs, equation 10, and
its transpose, the nodal loads of equation 22). Imports nothing of the project.
"""
