"""HOA v1 input and output (placeholder until implemented)."""


class HOAError(ValueError):
    pass


def write_hoa(aut):
    raise NotImplementedError


def read_hoa(text):
    raise NotImplementedError
