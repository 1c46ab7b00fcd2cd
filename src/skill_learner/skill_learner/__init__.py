"""NN and epsilon-SVR skill learners trained from recorded bags, with a 100 Hz command stream.

Public API (pure Python, no rclpy): the estimators :class:`NNSkill` and :class:`SVRSkill`
(``fit(demos)``, ``predict(X)``, ``save(dir)``, ``load(dir)``), :class:`SkillPolicy` with
``step(pos, prev_vel, t)`` and :func:`rollout`. They are imported on first use, so a joblib
worker that only needs the SVR search does not pay for importing torch.
"""

from importlib import import_module

_EXPORTS = {'NNSkill': 'skill_learner.nn', 'SVRSkill': 'skill_learner.svr',
            'SkillPolicy': 'skill_learner.policy', 'rollout': 'skill_learner.policy'}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    """Import a public name lazily."""
    if name not in _EXPORTS:
        raise AttributeError(f'module skill_learner has no attribute {name!r}')
    return getattr(import_module(_EXPORTS[name]), name)
