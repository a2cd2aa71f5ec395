"""The walker's model: the URDF walker in single support, its symbolic twin, the impact map."""
