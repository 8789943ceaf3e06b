"""Reproduce the shipped intent checkpoints: ``python training/intent_train.py [name ...]``.

Reads ``training/intent.json`` (one training configuration per checkpoint: the fields of
:class:`sa_arm.policy.intent_train.IntentTrainConfig`, ``net`` those of ``IntentNetConfig``) and
trains each listed one (default: all). The data files come from the ``collect`` commands in
``training/intent.md``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from sa_arm.policy.intent import IntentNetConfig
from sa_arm.policy.intent_train import IntentTrainConfig, train_intent


def main(names: list[str]) -> None:
    recipes = json.loads((Path(__file__).parent / "intent.json").read_text())
    for name in names or list(recipes):
        d = dict(recipes[name])
        net = IntentNetConfig.from_dict({**IntentNetConfig().to_dict(), **d.pop("net", {})})
        print(json.dumps(train_intent(IntentTrainConfig(net=net, name=name, **d)), indent=2))


if __name__ == "__main__":
    main(sys.argv[1:])
