"""Import a ROS map_server map and drive it.

Writes a small map.yaml and its PGM (4 x 4 m at 0.05 m per pixel, a wall
across the middle open at its right end, the map frame's origin at
(-2, -2)), imports it at a coarser 0.25 m cell (occupied pixels become boxes;
start and goal are given in map-frame metres and shifted with the map), and
drives RNA through it in physics.

    python examples/import_ros_map.py [OUT_DIR]      # default out/examples
"""

from __future__ import annotations

import sys
from pathlib import Path

import rna_bullet
from rna_bullet.importers import import_map
from rna_bullet.world import save_world

SIDE = 80  # pixels of 0.05 m


def write_map(folder: Path) -> Path:
    """map.yaml + map.pgm as map_server reads them: 254 free, 0 occupied, row 0 at the top."""
    pixels = bytearray([254] * SIDE * SIDE)
    for row in range(38, 42):  # y 1.9 .. 2.1 m above the map's lower edge
        for col in range(60):  # x 0 .. 3 m: the way round is at the right
            pixels[row * SIDE + col] = 0
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "map.pgm").write_bytes(f"P5\n{SIDE} {SIDE}\n255\n".encode() + bytes(pixels))
    yaml = folder / "map.yaml"
    yaml.write_text("image: map.pgm\nresolution: 0.05\norigin: [-2.0, -2.0, 0.0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return yaml


def main(out: str = "out/examples") -> int:
    yaml = write_map(Path(out) / "ros_map")
    imported = import_map(yaml, cell=0.25, start=(-1.5, -1.5), goal=(-1.5, 1.5))  # map-frame metres
    print(imported.summary())
    world_file = save_world(imported.world, Path(out) / "ros_map.toml")  # the same as: rna-bullet import map.yaml ...
    result = rna_bullet.run(world_file, planner="rna", seed=0)
    print(result)
    print(f"wrote {world_file}: {len(imported.world.boxes)} boxes, the field shifted by {imported.shift} m from the map frame")
    return 0 if result.status == "arrived" else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
