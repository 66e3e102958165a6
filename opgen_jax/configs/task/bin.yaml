# Built-in procedural task 'bin' (opgen_jax/world/tasks/bin.py).
name: bin
