# Built-in procedural task 'drill' (opgen_jax/world/tasks.py).
name: drill
