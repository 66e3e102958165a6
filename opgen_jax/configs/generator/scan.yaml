# generator=scan: The ~600-view ground-truth hemispherical scan (the Upper Bound's data; generator.scan.*).
# Reads the true object: not one-shot.
generator: scan
