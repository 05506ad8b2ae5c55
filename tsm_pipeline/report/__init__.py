"""The report stage: ``tsm report`` reads the result store and writes reports/index.html, index.md, figures/.

Entry point: ``build_report(store_path, out_dir="reports", studies=None) -> Path``.
"""

from .build import Report, assemble, build, build_report

__all__ = ["Report", "assemble", "build", "build_report"]
