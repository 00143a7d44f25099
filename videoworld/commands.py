"""The registry of ``videoworld`` subcommands other than the LightningCLI verbs.

Each entry names ``module:function``; the function takes the rest of the command line
(``main(argv)``, optionally ``prog=``) and parses its own arguments, so ``--help`` works for each.
Only names live here: listing the commands imports nothing heavy.
"""

from videoworld.cli import register

# data recipes (data_recipes/) and data tools
register(
    "data",
    "shard-info",
    "videoworld.data.info:main",
    "print the manifest and first sample of a shard split",
)
register(
    "data",
    "go-selfplay",
    "data_recipes.go_selfplay:main",
    "GNU Go self-play games as SGF (resumable)",
)
register(
    "data",
    "go-import",
    "data_recipes.go_import:main",
    "import 9x9 SGF games from a folder, .zip or .tar",
)
register(
    "data",
    "go-label",
    "data_recipes.go_label:main",
    "oracle labels (GNU Go level 10) for the test split",
)
register(
    "data",
    "go-shards",
    "data_recipes.go_shards:main",
    "render games to Go frame shards (train/val/test)",
)
register(
    "data",
    "stats",
    "data_recipes.go_stats:main",
    "Video-GoBench statistics (supplement C): JSON and PNG plots",
)
register(
    "data",
    "robot-demos",
    "data_recipes.robot_demos:main",
    "scripted-expert tabletop episodes to robot shards",
)
register(
    "data",
    "robot-expert-eval",
    "data_recipes.robot_expert_eval:main",
    "success of the scripted expert per task",
)
register(
    "data",
    "robot-bench",
    "data_recipes.robot_bench:main",
    "benchmark robot data generation (frames/s)",
)
register(
    "data",
    "robot-media",
    "data_recipes.robot_media:main",
    "scene picture and expert rollout videos (docs/robot)",
)

# stage tools
register(
    "idm",
    "label-curve",
    "videoworld.idm.label_curve:main",
    "IDM accuracy against label fraction (trains one IDM per fraction, PNG)",
)

# evaluation and play
register(
    "eval",
    "go",
    "videoworld.evaluate.shortcuts:eval_go",
    "the Go evaluation stage (videoworld test --config configs/eval.yaml)",
)
register(
    "eval",
    "robot",
    "videoworld.evaluate.shortcuts:eval_robot",
    "the robot evaluation stage (configs/robot/eval.yaml)",
)
register(
    "gtp", "", "videoworld.evaluate.gtp_server:main", "the agent as a GTP v2 engine on stdin/stdout"
)
