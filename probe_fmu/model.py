"""The probe's model: no state, no computation."""

OUTPUTS = tuple(f"y{i}" for i in range(8))


class NullModel:
    """Eight outputs that stay 0; ``step`` does nothing."""

    def __init__(self):
        for name in OUTPUTS:
            setattr(self, name, 0.0)

    def step(self, time, step_size, *inputs):
        pass

    def get_state(self):
        return {}

    def set_state(self, state):
        pass
