# Built-in procedural task 'plane' (opgen_jax/world/tasks/plane.py).
name: plane
