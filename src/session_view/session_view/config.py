"""Parameters of ``session_view`` and the learner settings it draws (β_l, β_u, M, μ), no rclpy.

The view draws β_l and β_u of (14) and the mean of the last M values of J, and g(φ) of (4)
with the kernel width μ: values of the learner's configuration. It reads them as the learner
does, from the learner's parameter files (``learner_params``: the same files, in the same order,
later files winning), so that there is one place to set them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from gait_common.config import Config, ConfigError, param
from gait_common.params import read_params_file
from pi2aan_controller.config import PI2AANConfig

__all__ = ["ViewConfig", "learner_config"]


@dataclass(frozen=True)
class ViewConfig(Config):
    """What the view serves, how often it redraws and how much it keeps."""

    node_name = "session_view"
    address: str = param("127.0.0.1", doc="address the page is served on (0.0.0.0: every interface)")
    port: int = param(5006, lo=0, hi=65535, doc="TCP port of the page (0: any free port, printed at start)")
    update_hz: float = param(4.0, lo=0.5, hi=20.0, doc="redraws of the page per second, whatever the sample rate",
                             unit="Hz")
    window_s: float = param(4.0, lo=0.5, hi=60.0, doc="the last seconds of samples the ankle and torque panels show",
                            unit="s")
    buffer_samples: int = param(24000, lo=100, hi=1_000_000,
                                doc="per-sample ring buffers (at least window_s x the sample rate)")
    max_points: int = param(5000, lo=10, hi=1_000_000, doc="J values and landscapes kept for the history plots")
    learner_params: str = param(
        "", doc="the learner's parameter files, comma-separated, later ones winning (as the learner reads them); "
                "empty: the learner's defaults")

    def check(self) -> None:
        if not self.address:
            raise ConfigError("parameter 'address' = '': expected an address to serve on, e.g. 127.0.0.1")


def learner_config(paths: str) -> PI2AANConfig:
    """The learner's configuration from its parameter files (``a.yaml,b.yaml``), as ``pi2aan_learner``
    reads them: the shared ``/**`` sections, then its own, each file over the one before. Keys that
    are no learner setting (``use_sim_time``) are not the view's concern and are left out."""
    names = {f.name for f in dataclasses.fields(PI2AANConfig)}
    values: dict[str, object] = {}
    for path in [p.strip() for p in paths.split(",") if p.strip()]:
        try:
            section = read_params_file(path).for_node(PI2AANConfig.node_name)
        except ConfigError as exc:
            raise ConfigError(f"parameter 'learner_params': {exc}") from None
        values.update({k: v for k, v in section.items() if k in names})
    try:
        return PI2AANConfig.from_mapping(values, source=f"learner_params {paths}")
    except ConfigError as exc:
        raise ConfigError(f"parameter 'learner_params': {exc}") from None
