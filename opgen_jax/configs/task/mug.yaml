# Built-in procedural task 'mug' (opgen_jax/world/tasks.py).
name: mug
