"""The paper's ablations as steering sweeps: `NAME` (default values) or `NAME=v1,v2,...`.

- `gamma`: guidance strength of embodisteer (paper Fig. 5);
- `lambda_cbf`: CBF-QP regularisation of embodisteer (paper Table 4);
- `schedule`: scheduled vs constant gamma for embodisteer (paper Table 5);
- `rho`: cost-gradient scale of joint_cg (paper Fig. 8);
- `d_safe`: embodisteer's safety margin (m), against the protocol's per-layout value (0.03 m): the authors' 0.05 /
  0.07 m (results/protocol/README.md).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Ablation", "ABLATIONS", "parse_ablation"]


@dataclass(frozen=True)
class Ablation:
    """A swept steering field: which method it belongs to and the values to run."""

    name: str
    field: str
    method: str
    values: tuple[str, ...]

    def overrides(self, value: str) -> list[str]:
        """Policy config overrides (`--steering.*=...`) for one value."""
        if self.name == "schedule":
            return [f"--steering.constant_gamma={'true' if value == 'constant' else 'false'}"]
        return [f"--steering.{self.field}={value}"]


ABLATIONS = {
    "gamma": Ablation("gamma", "gamma", "embodisteer", ("0.0", "0.5", "1.0", "2.0", "4.0")),
    "lambda_cbf": Ablation("lambda_cbf", "lambda_cbf", "embodisteer", ("0.0", "0.001", "0.01", "0.1", "1.0")),
    "schedule": Ablation("schedule", "constant_gamma", "embodisteer", ("scheduled", "constant")),
    "rho": Ablation("rho", "rho", "joint_cg", ("0.1", "0.5", "1.0", "2.0", "5.0")),
    "d_safe": Ablation("d_safe", "d_safe", "embodisteer", ("0.03", "0.05", "0.07")),
}


def parse_ablation(spec: str) -> Ablation:
    """`gamma` or `gamma=0.5,1,2` -> Ablation; unknown names and bad values name the allowed ones."""
    name, _, values = spec.partition("=")
    name = name.strip()
    if name not in ABLATIONS:
        raise ValueError(f"ablation {name!r} unknown; choose from {list(ABLATIONS)} (optionally NAME=v1,v2)")
    base = ABLATIONS[name]
    if not values:
        return base
    vals = tuple(v.strip() for v in values.split(",") if v.strip())
    if name == "schedule":
        bad = [v for v in vals if v not in ("scheduled", "constant")]
        if bad:
            raise ValueError(f"ablation schedule values {bad} unknown; choose from ['scheduled', 'constant']")
    else:
        for v in vals:
            try:
                if float(v) < 0:
                    raise ValueError
            except ValueError:
                raise ValueError(f"ablation {name} value {v!r} must be a number >= 0") from None
    if not vals:
        raise ValueError(f"ablation {name} has no values after '='")
    return Ablation(base.name, base.field, base.method, vals)
