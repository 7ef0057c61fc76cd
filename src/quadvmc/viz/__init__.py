"""Visualisation on MuJoCo: offscreen video (render) and the interactive viewer."""
