# generator=hull: Space carving of the demo's masks + symmetry completion (the default; options: generator.hull.*).
generator: hull
