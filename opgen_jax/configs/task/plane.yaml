# Built-in procedural task 'plane' (opgen_jax/world/tasks.py).
name: plane
