# generator=oracle: Ground-truth renders at the query poses, degraded by generator.oracle.level (0 = perfect).
# Reads the true object: a reference, not a one-shot method.
generator: oracle
