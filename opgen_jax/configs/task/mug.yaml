# Built-in procedural task 'mug' (opgen_jax/world/tasks/mug.py).
name: mug
