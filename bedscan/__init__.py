"""bedscan: serial-section photographs of resin-set packed beds to voxel beds, and back.

The command line is ``bedscan`` (:mod:`bedscan.cli`); see ``bedscan --help``. Anything that
chains several stages (validate, regress, demo) is in :mod:`bedscan.workflows`, which this
package does not import.
"""

from compare import __version__

from ._export import (ExportError, PelletSurfaces, container_surfaces, export_stl,
                      pellet_surfaces, read_poses, voxel_surface, write_poses, write_stl)
from ._load import ScanError, Sections, load_sections
from ._render import RenderTruth, render
from ._scan import scan
from ._synthetic import cylinder_bed, procedural_bed

__all__ = ["__version__", "scan", "render", "ScanError", "Sections", "load_sections",
           "RenderTruth", "procedural_bed", "cylinder_bed",
           "export_stl", "pellet_surfaces", "container_surfaces", "voxel_surface",
           "write_stl", "write_poses", "read_poses", "PelletSurfaces", "ExportError"]
