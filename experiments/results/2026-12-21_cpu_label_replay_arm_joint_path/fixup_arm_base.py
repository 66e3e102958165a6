"""Adds `config.atg.arm_base = "auto"` to this folder's replays written before label_replay.py
recorded it (2026-12-21): they ran the code of commit 2531546, where "auto" is the only value the
defaults give. Run once in this folder; a file that has the key is left as it is."""
import json
from pathlib import Path

for f in sorted(Path(__file__).parent.glob("*_seed0_*.json")):
    d = json.loads(f.read_text())
    atg = d.get("config", {}).get("atg")
    if atg is not None and "arm_base" not in atg:
        d["config"]["atg"]["arm_base"] = "auto"
        f.write_text(json.dumps(d, indent=1))
        print("added arm_base to", f.name)
