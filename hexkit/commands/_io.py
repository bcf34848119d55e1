"""What the subcommands share: output checks and writers, the parameters a command's JSON
records (:mod:`hexkit.io`), and progress bars (:mod:`hexkit.progress`)."""

from ..io import OutputError, check_outputs, cli_parameters, provenance, save_figure, write_json, write_text, wrote
from ..progress import progress_bar

__all__ = ["OutputError", "check_outputs", "cli_parameters", "progress_bar", "provenance", "save_figure",
           "write_json", "write_text", "wrote"]
