"""The registry of ``videoworld`` subcommands other than the LightningCLI verbs.

Each entry names ``module:function``; the function has the signature
``main(argv: list[str], prog: str) -> int | None`` and parses its own arguments (``--help``).
Only names live here, so listing the commands imports nothing heavy.
"""

from videoworld.cli import register

register("data", "shard-info", "videoworld.data.info:main", "print the manifest and first sample of a shard split")
register("gtp", "", "videoworld.evaluate.gtp_server:main", "the agent as a GTP v2 engine on stdin/stdout")
