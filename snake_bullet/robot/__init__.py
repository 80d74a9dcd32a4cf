"""The robot: the basic unit, the N-unit URDF generator and its memo."""
