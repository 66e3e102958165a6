# Built-in procedural task 'fryer' (opgen_jax/world/tasks/fryer.py).
name: fryer
