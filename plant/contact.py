"""Toe-ground contact of the Exudyn plants: one sphere-triangle penalty pair per triangle.

The minimal-coordinate plant has its own law (:func:`plant.kane.contact`); the two are
checked against each other in ``tests/plant/test_contact_laws.py``: the same normal
forces on the faces and beside the creases, the same regularised Coulomb friction, and
two differences. Within 3.5 mm of a crease Exudyn counts two contacts where the minimal
law takes the closest face (0.16 mm of height at most). Exudyn's friction acts on the
slip of the contact point, which includes the toe's spin; the minimal law uses the toe
centre's velocity.
"""

from __future__ import annotations

import exudyn as exu
import exudyn.utilities as eu

from .terrain import Terrain


def add_sphere_terrain_pairs(mbs, sphere_marker: int, ground_marker: int, terrain: Terrain,
                             radius: float, friction: float, friction_zone: float,
                             stiffness: float, damping: float) -> list[int]:
    """Add one ``ObjectContactSphereTriangle`` per ground triangle for one sphere.

    Parameters
    ----------
    mbs : exudyn MainSystem
        The system to add to.
    sphere_marker : int
        Rigid-body marker at the sphere's centre (the toe).
    ground_marker : int
        Rigid-body marker of the ground at the world origin (the triangles are given in it).
    terrain : Terrain
        Ground profile; its faces and the edges :meth:`Terrain.mesh_with_edges` flags.
    radius : float
        Sphere radius, m.
    friction : float
        Coulomb coefficient.
    friction_zone : float
        Slip speed up to which friction grows linearly, m/s.
    stiffness, damping : float
        Normal penalty stiffness (N/m) and damping (N.s/m).

    Returns
    -------
    list of int
        The contact objects, in the terrain's triangle order.
    """
    points, triangles, edges = terrain.mesh_with_edges()
    objects = []
    for tri, flags in zip(triangles, edges, strict=True):
        node = mbs.AddNode(eu.NodeGenericData(initialCoordinates=[1.0, 0.0, 0.0, 0.0],
                                              numberOfDataCoordinates=4))
        objects.append(mbs.AddObject(eu.ObjectContactSphereTriangle(
            markerNumbers=[sphere_marker, ground_marker], nodeNumber=node, sphereRadius=radius,
            trianglePoints=exu.Vector3DList([points[i] for i in tri]), includeEdges=flags,
            dynamicFriction=friction, frictionProportionalZone=friction_zone,
            contactStiffness=stiffness, contactDamping=damping)))
    return objects
