# Built-in procedural task 'coffee_pot' (opgen_jax/world/tasks.py).
name: coffee_pot
