"""Blender-free bridge between design specs and the native rod engine."""
