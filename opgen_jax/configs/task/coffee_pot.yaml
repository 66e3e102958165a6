# Built-in procedural task 'coffee_pot' (opgen_jax/world/tasks/coffee_pot.py).
name: coffee_pot
