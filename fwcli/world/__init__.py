"""The world: scene meshes, their generators, the depth camera and collision checks."""
