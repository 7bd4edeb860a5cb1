"""A deliberately naive detector, to check that benchmark-detector scores user classes."""


class Verdict:
    kind = "inner"


class AlwaysInner:
    def __init__(self, ratios, sample_rate):
        self.blocks = 0

    def push(self, t0, samples, angle, speed):
        self.blocks += 1

    def evaluate(self):
        return Verdict() if self.blocks >= 10 else None
