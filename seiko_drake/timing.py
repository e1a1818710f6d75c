"""The SEIKO pipeline's period and look-ahead: the library defaults, defined once.

A scenario sets them once, in ``pipeline.period_s`` and ``pipeline.lookahead_s``
(seiko_drake.scenario.PipelineConfig), and the pipeline hands them to every system; the
systems' configs carry no period of their own (docs/algorithm.md#timing-and-pipeline-wiring).
"""

__all__ = ["PERIOD_S", "LOOKAHEAD_S"]

#: The 500 Hz tick of both SEIKO QPs, the filters and the admittance (paper Sec. V).
PERIOD_S: float = 0.002
#: theta_d_ahead = theta_d + LOOKAHEAD_S theta_d_rate, the open-loop joint command that
#: compensates the servo's delay (docs/algorithm.md#after-the-solve).
LOOKAHEAD_S: float = 0.006
