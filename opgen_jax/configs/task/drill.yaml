# Built-in procedural task 'drill' (opgen_jax/world/tasks/drill.py).
name: drill
