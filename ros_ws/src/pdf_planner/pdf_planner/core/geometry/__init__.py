"""Geometry of W: convex polygons and distances, and where W lies on the Earth."""
