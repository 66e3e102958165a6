# Built-in procedural task 'bin' (opgen_jax/world/tasks.py).
name: bin
