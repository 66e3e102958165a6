# Built-in procedural task 'fryer' (opgen_jax/world/tasks.py).
name: fryer
