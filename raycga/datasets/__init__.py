"""Datasets: rigs x scenes x trajectories, rendered with exact ground truth,
resumably, on Dask from one machine to a cluster (``raycga dataset``).

- :mod:`.manifest`: the manifest format (TOML), its validation and its
  expansion into a plan of frames (:func:`load_manifest`);
- :mod:`.scenes`: shipped, XML and procedural scenes, and the rig put into them;
- :mod:`.frames`: one frame rendered and written whole, on a worker;
- :mod:`.layout`: the dataset folder, its index and how a frame is verified;
- :mod:`.engine`: the run (:func:`run_dataset`) on a LocalCluster, an existing
  Dask cluster or in this process, and the estimates of ``--dry-run``.

From Python::

    from raycga.datasets import run_dataset, dry_run
    print(dry_run("raycga/datasets/examples/para_lines.toml"))
    summary = run_dataset("raycga/datasets/examples/para_lines.toml", "data/para_lines")
    print(summary.line())
    gt = frame_groundtruth("data/para_lines", read_index("data/para_lines")[0]["frame_id"])

The shipped example manifests are in :data:`EXAMPLES` (installed with the
package).
"""
from __future__ import annotations

from pathlib import Path

from .engine import Summary, calibrate, dry_run, estimate, run_dataset
from .frames import frame_groundtruth
from .layout import INDEX_COLUMNS, read_index, verify_frame
from .manifest import FORMAT, ManifestError, Plan, load_manifest, parse_manifest

__all__ = ["run_dataset", "dry_run", "estimate", "calibrate", "Summary",
           "load_manifest", "parse_manifest", "Plan", "ManifestError", "FORMAT",
           "read_index", "verify_frame", "frame_groundtruth", "INDEX_COLUMNS", "EXAMPLES"]

#: The folder of the example manifests shipped with raycga.
EXAMPLES = Path(__file__).resolve().parent / "examples"
