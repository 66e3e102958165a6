"""The Zero123++ twin's stand-in for the two names of `torch` its runner uses (dtype, Generator)."""

float16 = "float16"


class Generator:
    def __init__(self, device=None):
        self.device, self.seed = device, 0

    def manual_seed(self, seed):
        self.seed = int(seed)
        return self


class Tensor:  # libraries probe `torch.Tensor` once `torch` is imported (scipy's array-API helpers)
    pass
