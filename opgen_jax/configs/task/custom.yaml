# A user's textured mesh imported as a grasp task: `task=custom task.mesh=/path/to/object.obj`
# (OBJ+MTL+texture, GLB, or PLY with vertex colours). Scaled so its largest extent is 18 cm unless
# task.scale (metres per mesh unit) is given.
name: custom
mesh: null
scale: null
