"""The paper scenario's lockstep record, as a digest: refactors must leave it bit-identical.

`python tests/record_golden.py --write` runs examples/four_dots.yaml and rewrites
tests/data/paper_lockstep_record.json; do that only for a change meant to alter behaviour, and say
so in the commit. The digest is only comparable where the floating-point path is the same (the
renderer is JIT-compiled for the host CPU), so the environment it was made in is stored with it."""

from __future__ import annotations

import hashlib
import json
import platform
import sys
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "four_dots.yaml"
GOLDEN = Path(__file__).resolve().parent / "data" / "paper_lockstep_record.json"
DIGESTED = ("steps.jsonl", "goal.json")  # summary.json holds wall times


def environment() -> dict:
    """What the record's floating-point path depends on besides the code."""
    cpuinfo = Path("/proc/cpuinfo").read_text().splitlines() if Path("/proc/cpuinfo").exists() else []
    model = next((line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("model name")),
                 platform.processor())
    flags = next((line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("flags")), "")
    versions = {name: metadata.version(name) for name in ("numpy", "sapien", "opencv-python-headless")
                if _installed(name)}
    return {"python": platform.python_version(), "machine": platform.machine(), "cpu": model,
            "cpu_flags_sha256": hashlib.sha256(flags.encode()).hexdigest()[:16], **versions}


def _installed(name: str) -> bool:
    try:
        metadata.version(name)
    except metadata.PackageNotFoundError:
        return False
    return True


def run_and_digest(run_root: Path) -> dict:
    """Run the paper scenario (lockstep) into run_root; the sha256 of each recorded file and the step count."""
    from uvs_core.config import load_pipeline
    from uvs_core.host import PluginHost
    from uvs_core.runtime.runner import run_pipeline

    pipeline = load_pipeline(EXAMPLE, PluginHost(), [
        f"record.dir={run_root}", "record.name=golden", "record.plots=false", "record.progress=false"])
    result = run_pipeline(pipeline)
    digests = {name: hashlib.sha256((result.run_dir / name).read_bytes()).hexdigest() for name in DIGESTED}
    return {"steps": result.summary["steps"], "exit_code": result.exit_code, "sha256": digests}


def main(argv: list[str]) -> int:
    import tempfile
    if argv != ["--write"]:
        print(__doc__)
        return 2
    with tempfile.TemporaryDirectory() as run_root:
        record = run_and_digest(Path(run_root))
    GOLDEN.write_text(json.dumps({"environment": environment(), **record}, indent=2) + "\n")
    print(f"wrote {GOLDEN.relative_to(ROOT)}: {record}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main(sys.argv[1:]))
