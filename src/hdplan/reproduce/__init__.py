"""The paper's Tables 1 and 2 on our maps, their relations, an alpha sweep, and benchmarks.

Noborio, Maeda, Urakawa (IROS 1999) compare BF, A*, Class1 and HD-I by the number
N of visited nodes, the sum S of moving distances and the path length P, on a 2-D
512 x 512 map (Table 1) and on the 128^3 C-space of a 3-DOF arm (Table 2), and state
relations between them (docs/design.md, section 9). This package runs the same
comparisons on

- Table 1: the shipped 2-D map ``models/maps/paper512.png`` (drawn by
  :func:`draw_paper_map` to resemble the paper's Fig. 2-6) and the Moving AI maze
  ``maze512-1-1`` (its last, longest scenario), with BF, A*, Class1 CW and CCW and
  HD-I at alpha = 0.03;
- Table 2: the shipped arm scenes ``scene`` and ``scene_mesh`` at resolution 7
  (128^3), planned lazily (every cell checked with MuJoCo when first sensed), with
  BF, A* and HD-I at alpha = 0.5;

checks every relation of the paper on each (:func:`check_relations`; "≫" means a
ratio of at least :data:`MUCH`), sweeps HD-I's alpha, and draws the pictures
(Fig. 2-6 and Fig. 10 styles).

The entry points: :func:`reproduce` runs everything and writes the folder it is given
(the scripts give :func:`default_out_dir`, ``renders/tables/``; :func:`write_results`
assembles ``RESULTS.md`` from the JSON files there);
:func:`run_bench` measures hdplan against its peers (a bare MuJoCo loop,
scikit-image's MCP, classifying the whole grid first, rendering speed) and
:func:`write_bench` writes it; :func:`draw_paper_map` draws the Table-1 map.
``scripts/reproduce_tables.py``, ``scripts/bench.py`` and
``scripts/make_paper_map.py`` call them. Everything else is imported from its
module (below).

Nothing here prints: progress goes to a ``log`` callback.

Modules, by concept (a module imports only modules listed above it, and ``_common``):

- ``relations``: the paper's numbers (:data:`PAPER_TABLE1`, :data:`PAPER_TABLE2`),
  :class:`Numbers`, :class:`RelationSpec`, :class:`Relation`, :func:`check_relations`.
- ``paper_map``: the Table-1 map, its generator :func:`draw_paper_map`, load and
  save, and its README text.
- ``maze``: the maze's problem (:func:`load_maze`; the folder: :mod:`hdplan.targets`).
- ``table_runs``: one table (:func:`run_table`, :class:`TableRun`), why failed
  relations failed.
- ``table_outputs``: a table's Markdown, text and JSON writers, and its pictures.
- ``sweep``: HD-I's alpha sweep (:func:`alpha_sweep`), its table and plot.
- ``results``: ``RESULTS.md`` from the JSON files (:func:`write_results`).
- ``pipeline``: the tables on the shipped maps and scenes, and :func:`reproduce`.
- ``bench``: the benchmarks (:func:`run_bench`, :func:`write_bench`).

``_common`` holds what they share: the ``Log`` and ``BoolGrid`` types, the symbols
and number spelling of the outputs, and :func:`default_out_dir`; ``prose.md`` the
report's sentences (templates read by ``_common.prose``).
"""

from __future__ import annotations

from hdplan.reproduce._common import default_out_dir
from hdplan.reproduce.bench import run_bench, write_bench
from hdplan.reproduce.paper_map import draw_paper_map
from hdplan.reproduce.pipeline import Reproduction, reproduce
from hdplan.reproduce.results import write_results

__all__ = [
    "Reproduction",
    "default_out_dir",
    "draw_paper_map",
    "reproduce",
    "run_bench",
    "write_bench",
    "write_results",
]
