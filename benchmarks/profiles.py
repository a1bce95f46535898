"""Benchmark profiles: what is trained, on which observations, with which (shared) sizes.

QIL and ACT get exactly the same ACT fields (backbone, transformer sizes, chunking, optimizer, steps,
batch size, seeds); QIL adds only its own quantizer fields.
"""

import json
from dataclasses import dataclass, field, replace

TASKS = ("StackCubes-v0", "BoxLid-v0", "RingInsertion-v0")


@dataclass(frozen=True)
class Profile:
    name: str
    tasks: tuple[str, ...]
    obs_type: str  # the panda env's obs_type for recording and evaluation
    shared_args: tuple[str, ...]  # lerobot-train arguments given to both policies (--policy.* fields, mostly)
    qil_args: tuple[str, ...]
    steps: int
    batch_size: int
    train_seeds: tuple[int, ...]
    n_demos: int = 30
    demo_seed: int = 0  # demos use seeds [demo_seed, ...); evaluation seeds start far away
    demo_seeds: tuple[int, ...] = ()  # the demos' seeds listed instead (`lerobot-panda-record --seed-list`)
    eval_seed: int = 100_000
    eval_episodes: int = 50
    image_size: tuple[int, int] | None = None
    device: str = "cpu"
    object_offsets: bool = False  # the panda env's `object_offsets` observations, for recording, training and eval
    fine_offsets: bool = False  # with them, the env's `fine_offsets` (tanh(offset / 1 cm)) too
    action_type: str = "joint_pos"  # the panda env's action space, for recording and eval (`grip_pose`: IK in the env)
    sort_distractors: bool = False  # the panda env's `sort_distractors` observations, for recording, training and eval
    perturb_waypoints: bool = False  # demos by the recorder's perturbed expert (evaluation is unchanged)
    expert_pauses: bool = True  # False: demos by the expert without its in-place re-aims (`--no-pauses`)
    grasp_misses: bool = False  # demos by the expert that pinches off the object's centre (`--grasp-misses`)
    save_freq: int = 0  # checkpoint every this many steps (0: only the last); steps_curve evaluates each
    eval_overrides: dict = field(default_factory=dict)  # --policy.* fields for lerobot-eval and latency
    # (profile, step): train on that profile's training data plus recovery_demos.py's episodes, driven by
    # its QIL seed-1 checkpoint at that step (one HG-DAgger iteration; a recovery profile as the source
    # makes a second one)
    recovery_from: tuple[str, int] | None = None
    recovery_args: tuple[str, ...] = ()  # extra recovery_demos.py arguments (handovers, new layouts)
    demo_repeats: int = 1  # a recovery profile's demos, this many times over beside its recovery episodes
    # train on the demos plus this many copies of each with RingInsertion's distractors redrawn
    # (distractor_copies.py): the expert's actions, which never read them, over other layouts of them
    distractor_copies: int = 0
    redrawn_rows: tuple[str, ...] = ("ring", "stand")  # the rows whose distractors those copies redraw
    # train on the demos plus this many copies of each one's placing segment (placing_copies.py): the
    # frames from the carried object's arrival near its target's axis to the end, sampled more often
    placing_copies: int = 0
    # train on the demos plus this many copies of each moved to a new layout of the picked object and its goal
    # (RingInsertion's red ring and stand, StackCubes' cubes; lerobot-panda-move-demos): the expert's motion
    # carried to layouts the 30 demos leave out, by FK and IK
    warp_copies: int = 0
    # the moved copies verified in the simulator (`lerobot-panda-move-demos --verify`): a layout whose copy's
    # joint targets, played open loop there, do not do the task is redrawn
    verify_copies: bool = False
    # (profile, "pinch" | "lift"): that profile's training data (demos by another expert: `grasp_misses`) joins
    # this one's from the pinch or the lift on (pinch_segments.py): the placement from pinches this profile's
    # demos do not show, without their approach
    pinch_segments_from: tuple[str, str] | None = None
    # train on that data plus this many retry segments per demo layout (retry_segments.py): the expert sets
    # RingInsertion's ring on the peg's top off the axis, then lifts it, re-centres it and inserts it
    retry_segments: int = 0
    retry_unstick_mm: float = 0.0  # those retries begin with a quick lift of the hand this far (0: they do not)
    # profiles that differ from this one only in name, tasks and training seeds: the report pools their
    # finished runs with this profile's (mean and std over seeds), their other seeds and the tasks this one
    # lacks, so extra seeds and tasks can be run task by task
    seeds_from: tuple[str, ...] = ()
    # a profile that differs from this one only in name, QIL's arguments, training seeds and more tasks:
    # ACT's runs live in its run directory (same ACT arguments, checked), so they are trained once for both
    act_from: str | None = None
    # a profile that differs from this one only in name, training seeds and fewer steps: each run starts as a
    # copy of that profile's run of the same (task, policy, seed), LeRobot's resume trains it on from its last
    # checkpoint to `steps`, on that profile's data (so its first steps are that run's, not a rerun of them)
    continues: str | None = None

    def __post_init__(self) -> None:
        if self.fine_offsets and not self.object_offsets:
            raise ValueError(f"profile {self.name!r}: `fine_offsets` needs `object_offsets`")
        if self.demo_seeds and (len(self.demo_seeds) != self.n_demos or self.demo_seed):
            raise ValueError(f"profile {self.name!r}: `demo_seeds` must list `n_demos` seeds and leave `demo_seed` 0")
        if self.distractor_copies and (self.recovery_from or self.sort_distractors or self.obs_type != "state"):
            raise ValueError(
                f"profile {self.name!r}: `distractor_copies` copies state demos listed by colour, without recoveries"
            )
        if self.demo_repeats != 1 and (self.recovery_from is None or self.demo_repeats < 2):
            raise ValueError(
                f"profile {self.name!r}: `demo_repeats` repeats a recovery profile's demos, 2 or more times"
            )
        if self.warp_copies and (
            not set(self.tasks) <= {"RingInsertion-v0", "StackCubes-v0"}
            or self.recovery_from
            or self.distractor_copies
            or self.placing_copies
            or self.sort_distractors
            or self.fine_offsets
            or self.obs_type != "state"
        ):
            raise ValueError(
                f"profile {self.name!r}: `warp_copies` moves RingInsertion (listed by colour) or StackCubes state "
                "demos, without fine offsets, recoveries or other copies"
            )
        if self.verify_copies and not self.warp_copies:
            raise ValueError(f"profile {self.name!r}: `verify_copies` verifies moved copies: set `warp_copies`")
        if self.retry_segments and (self.tasks != ("RingInsertion-v0",) or self.obs_type != "state"):
            raise ValueError(f"profile {self.name!r}: `retry_segments` joins RingInsertion state data")
        if self.retry_unstick_mm and not self.retry_segments:
            raise ValueError(f"profile {self.name!r}: `retry_unstick_mm` shapes `retry_segments`, which it lacks")
        if self.continues and any(a.startswith("--scheduler.") for a in self.shared_args):
            raise ValueError(f"profile {self.name!r}: `continues` resumes a constant learning rate, not a schedule")
        if self.placing_copies and (self.recovery_from or self.distractor_copies or self.obs_type != "state"):
            raise ValueError(
                f"profile {self.name!r}: `placing_copies` copies state demos, without recoveries or distractor copies"
            )

    @property
    def chains_data(self) -> bool:
        """Whether a recovery profile driven by this one joins its recoveries to this profile's training data
        (its recoveries or moved copies) rather than to the demos alone."""
        return bool(self.recovery_from or self.warp_copies)

    @property
    def demo_layouts(self) -> tuple[int, ...]:
        """The seeds of the demos' layouts (the expert's attempts; it succeeded on each in every profile here)."""
        return self.demo_seeds or tuple(range(self.demo_seed, self.demo_seed + self.n_demos))


# `python benchmarks/spread_demos.py`'s choice (a test checks it reproduces them)
SPREAD_DEMO_SEEDS = (33, 110, 160, 431, 483, 485, 548, 552, 662, 734, 875, 881, 906, 949, 971, 1059, 1140, 1297,
                     1334, 1507, 1902, 1912, 2138, 2148, 2183, 2429, 2435, 2441, 2479, 2812)  # fmt: skip

# QIL's default normalization, given to both: ACT's own mapping leaves observation.environment_state raw.
_NORMALIZE_ENV = "--policy.normalization_mapping=" + json.dumps(
    dict.fromkeys(("VISUAL", "STATE", "ENV", "ACTION"), "MEAN_STD")
)
_SMALL = (
    _NORMALIZE_ENV,
    "--policy.dim_model=128",
    "--policy.n_heads=4",
    "--policy.dim_feedforward=512",
    "--policy.n_encoder_layers=2",
    "--policy.n_decoder_layers=1",
    "--policy.n_vae_encoder_layers=2",
    "--policy.chunk_size=20",
    "--policy.n_action_steps=10",
    "--policy.latent_dim=32",
    "--policy.optimizer_lr=3e-4",
    "--policy.optimizer_lr_backbone=3e-4",
    "--policy.dropout=0.1",
    "--policy.pretrained_backbone_weights=null",
)
_QIL_VQ = ("--policy.quantizer=vq", "--policy.codebook_size=32")
# The profiles below ran when prior_weight's default was 1.0 (today it resolves from the observations: 0.01
# with cameras, 1.0 without); they name the value their cached runs were trained with.
_QIL = (*_QIL_VQ, "--policy.prior_weight=1")

# The first `cpu` profile: 4000 steps, chunks of 10 executed open loop. The ablations below build on it.
_CPU_4K = Profile(
    name="cpu-4k",
    tasks=TASKS,
    obs_type="state",
    shared_args=_SMALL,
    qil_args=_QIL,
    steps=4000,
    batch_size=64,
    train_seeds=(1,),
)
# Today's `cpu` profile: 3x the steps (QIL's StackCubes success still rose from 4000 to 12000, ACT's did not
# fall; results/steps_curve_cpu_StackCubes-v0.md) and both policies executed with ACT's temporal ensembling
# (a new chunk every step, overlapping chunks averaged with ACT's coefficient 0.01), which helped both there.
_CPU = replace(
    _CPU_4K,
    name="cpu",
    steps=12000,
    save_freq=4000,
    eval_overrides={"n_action_steps": 1, "temporal_ensemble_coeff": 0.01},
)

_CPU_100 = replace(_CPU_4K, name="cpu-100demos", tasks=("StackCubes-v0",), n_demos=100)
# The ablations below ran before kl_weight's default became 10 (ACT's): they name the value they ran with,
# so their cached results still describe their profile.
_QIL_KL0 = (*_QIL, "--policy.kl_weight=0")
_QIL_KL10 = (*_QIL, "--policy.kl_weight=10")

# The paper's image path on this CPU: two 64x64 cameras and the joint state, no object poses, so the
# policy must find the box in the images (its position varies over 10 x 16 cm). BoxLid, the task the
# state profiles solve fully, because 3000 steps at batch 16 (47-62 min per policy here) see a fifth of
# the `cpu-4k` profile's samples. policy_cost.py times this profile's sizes on StackCubes-v0 demos.
_CPU_PIXELS = Profile(
    name="cpu-pixels",
    tasks=("BoxLid-v0",),
    obs_type="pixels_agent_pos",
    shared_args=(*_SMALL, "--policy.vision_backbone=resnet18"),
    qil_args=_QIL,
    steps=3000,
    batch_size=16,
    train_seeds=(1,),
    image_size=(64, 64),
)

# `make demo`'s configuration (its sizes are _SMALL's: StackCubes, state, 3000 steps at batch 64, ensembled)
# with other training seeds, at prior_weight 0.01 (here) and 1.0 (`cpu-demo-pw1`): the demo had reached 56%
# at 0.01 and 72% at 1.0, one seed each. Was that the weight or the seed? (`--policies qil`)
_DEMO = replace(
    _CPU,
    name="cpu-demo",
    tasks=("StackCubes-v0",),
    steps=3000,
    save_freq=0,
    train_seeds=(2, 3),
    qil_args=(*_QIL_VQ, "--policy.prior_weight=0.01"),
)


def _replace_args(args: tuple[str, ...], swaps: dict[str, str]) -> tuple[str, ...]:
    """`args` with each key of `swaps` replaced by its value; a profile must not silently keep an old value."""
    for old in swaps:
        if old not in args:
            raise ValueError(f"{old} is not among {args}")
    return tuple(swaps.get(a, a) for a in args)


def _replace_arg(args: tuple[str, ...], old: str, new: str) -> tuple[str, ...]:
    """`args` with `old` replaced by `new` (see `_replace_args`)."""
    return _replace_args(args, {old: new})


def _with_shared_arg(base: Profile, old: str, new: str, **fields) -> Profile:
    """`base` with one argument of both policies swapped (`old` for `new`) and `fields` replaced."""
    return replace(base, shared_args=_replace_arg(base.shared_args, old, new), **fields)


def _with_chunk(base: Profile, chunk: int, **fields) -> Profile:
    """`base` with chunks of `chunk` actions, half of them executed open loop when chunked, and `fields` replaced."""
    swaps = {
        "--policy.chunk_size=20": f"--policy.chunk_size={chunk}",
        "--policy.n_action_steps=10": f"--policy.n_action_steps={chunk // 2}",
    }
    return replace(base, shared_args=_replace_args(base.shared_args, swaps), **fields)


_NO_DROPOUT = ("--policy.dropout=0.1", "--policy.dropout=0")  # (old, new) for _with_shared_arg: ACT's dropout off
# ACT's preset optimizer (AdamW, lr 3e-4 here, weight decay 1e-4, clip 10) with LeRobot's cosine decay to 0
# after 100 warm-up steps in place of its constant rate.
_COSINE = (
    "--use_policy_training_preset=false",
    "--optimizer.type=adamw",
    "--optimizer.lr=3e-4",
    "--optimizer.weight_decay=1e-4",
    "--scheduler.type=cosine_annealing_with_warmup",
    "--scheduler.num_warmup_steps=100",
)


# RingInsertion at 4000 steps with the env's `object_offsets`; `cpu-4k-ring-grip-pose`, `-wide` and `-sorted` vary it.
_RING_4K_RELATIVE = replace(
    _CPU,
    name="cpu-4k-ring-relative",
    tasks=("RingInsertion-v0",),
    steps=4000,
    train_seeds=(1, 2, 3),
    object_offsets=True,
)

# `_RING_4K_RELATIVE` on its demos and 4 copies of each moved to new layouts (`cpu-4k-ring-warp`), training seeds
# 1, 2; the longer, grasp-miss and segment profiles vary it.
_RING_4K_WARP = replace(_RING_4K_RELATIVE, name="cpu-4k-ring-warp", train_seeds=(1, 2), warp_copies=4)
# The moved copies plus the grasp-miss expert's from the lift on (`cpu-4k-ring-lift`, below)
_RING_4K_LIFT = replace(
    _RING_4K_WARP,
    name="cpu-4k-ring-lift",
    train_seeds=(1, 2, 3),
    pinch_segments_from=("cpu-4k-ring-grasp", "lift"),
)

# `cpu-4k-ring-lift` plus three retry segments per demo layout: the way off the peg's top the demos never show.
# Measured (seeds 1, 2): QIL 34, 32% (74, 42 without), ACT 72, 40% (50, 34); neither lifts a ring off the top
# (2 of 320 episodes), rings on the top are held there instead of let go, and the pick falls in three runs.
_RING_4K_RETRY = replace(_RING_4K_LIFT, name="cpu-4k-ring-retry", retry_segments=3)
# The same retries begun with a quick 20 mm lift, so the hand moves up from their first frame on. Measured (seed
# 1): QIL 46%, ACT 26%; 3 of 160 episodes lift a ring off the top, none inserted.
_RING_4K_RETRY_UNSTICK = replace(_RING_4K_RETRY, name="cpu-4k-ring-retry-unstick", retry_unstick_mm=20.0)

# One HG-DAgger iteration near the peg on top of the offsets: the 4000-step offsets checkpoint drives.
_RING_RELATIVE_RECOVERY = replace(
    _CPU,
    name="cpu-ring-relative-recovery",
    tasks=("RingInsertion-v0",),
    object_offsets=True,
    recovery_from=("cpu-4k-ring-relative", 4000),
)

PROFILES = {
    "cpu": replace(_CPU, seeds_from=("cpu-seed2", "cpu-seed3")),
    "cpu-4k": _CPU_4K,
    # Ablation: the `cpu-4k` profile's StackCubes run with the EMA codebook (`make bench PROFILE=cpu-ema POLICIES=qil`).
    "cpu-ema": replace(
        _CPU_4K,
        name="cpu-ema",
        tasks=("StackCubes-v0",),
        qil_args=("--policy.quantizer=ema", "--policy.codebook_size=32", "--policy.kl_weight=0"),
        act_from="cpu-4k",
    ),
    # Data scaling: the `cpu-4k` profile's StackCubes runs with 100 demos instead of 30, QIL with kl_weight=0
    # (`make bench PROFILE=cpu-100demos`).
    "cpu-100demos": replace(_CPU_100, qil_args=_QIL_KL0),
    # Ablation on that data: QIL with ACT's kl_weight (beta = 10, Eq. 15) before quantizing (now the default).
    "cpu-100demos-kl10": replace(_CPU_100, name="cpu-100demos-kl10", qil_args=_QIL_KL10, act_from="cpu-100demos"),
    # The same with the cpu-4k profile's 30 demos, RingInsertion first (QIL's largest gap to ACT there).
    "cpu-kl10": replace(
        _CPU_4K,
        name="cpu-kl10",
        tasks=("RingInsertion-v0", "StackCubes-v0"),
        qil_args=_QIL_KL10,
        act_from="cpu-4k",
    ),
    # Data scaling on RingInsertion, both policies at today's defaults (`make bench PROFILE=cpu-100demos-ring`).
    "cpu-100demos-ring": replace(_CPU_100, name="cpu-100demos-ring", tasks=("RingInsertion-v0",)),
    # Its QIL run with a second training seed: do `prior` and `recent_actions` really differ there?
    "cpu-100demos-ring-seed2": replace(
        _CPU_100, name="cpu-100demos-ring-seed2", tasks=("RingInsertion-v0",), train_seeds=(2,)
    ),
    # The `cpu` profile's StackCubes runs (QIL 18 points above ACT) and RingInsertion runs (QIL 4-8 below)
    # with a second training seed, for the spread.
    "cpu-seed2": replace(_CPU, name="cpu-seed2", tasks=("StackCubes-v0", "RingInsertion-v0"), train_seeds=(2,)),
    # A third StackCubes seed (ACT's first two differ by 20 points) and RingInsertion seed (QIL below ACT
    # on the first two, 1.5-1.9 standard errors each).
    "cpu-seed3": replace(_CPU, name="cpu-seed3", tasks=("StackCubes-v0", "RingInsertion-v0"), train_seeds=(3,)),
    # Too few steps? QIL's StackCubes run (seed 1) rose from 68 to 78 to 82% (ensembled) at 4000, 8000 and
    # 12000 steps while ACT's stayed at 64% (steps_curve_cpu_StackCubes-v0.md): the same run to 20000 steps,
    # checkpoints every 4000 (`steps_curve.py --profile cpu-20k-stack` evaluates each). Measured: 78% at 16000,
    # 84% at 20000, so it levels off (benchmarks/README, "Longer training").
    "cpu-20k-stack": replace(_CPU, name="cpu-20k-stack", tasks=("StackCubes-v0",), steps=20000),
    # The prior head's cross-entropy reaches the shared observation encoder; on collapsed latents its target
    # is the code of a noise sample, which nothing in the observation predicts. At 0.01 the head itself still
    # learns at Adam's full rate (only its loss reaches it) while the encoder gets 1% of that noise.
    # Measured at 4000 steps: 14% vs the `cpu-seed3` run's 16% (README, "The prior head's loss is not the gap").
    "cpu-ring-prior-weight": replace(
        _CPU,
        name="cpu-ring-prior-weight",
        tasks=("RingInsertion-v0",),
        train_seeds=(3,),
        qil_args=(*_QIL_VQ, "--policy.prior_weight=0.01"),
    ),
    # The `cpu` profile's RingInsertion runs stopped at 4000 steps: the baseline of the recovery profile below.
    # Seed 3 asks whether QIL's lead at 4000 steps on seed 1 (32 vs 18%) holds on another training seed.
    "cpu-4k-ring": replace(_CPU, name="cpu-4k-ring", tasks=("RingInsertion-v0",), steps=4000, train_seeds=(1, 3)),
    # The same with beta = 1: at 10 the latent collapses (mean_code_perplexity 1.0 from step ~70), at 0 it
    # carried the whole chunk (RingInsertion 0%). Does a latent in between keep information and help?
    # Measured: no (one code from step ~175; 22% in both modes vs 32%; README, "A weaker KL term").
    "cpu-4k-ring-kl1": replace(
        _CPU,
        name="cpu-4k-ring-kl1",
        tasks=("RingInsertion-v0",),
        steps=4000,
        qil_args=(*_QIL, "--policy.kl_weight=1"),
        act_from="cpu-4k-ring",
    ),
    # HG-DAgger on RingInsertion: the `cpu` run's 4000-step QIL checkpoint drives, the expert takes over
    # near the peg, and its recoveries join the 30 demos (benchmarks/recovery_demos.py); 4000 steps, ensembled.
    "cpu-4k-ring-recovery": replace(
        _CPU,
        name="cpu-4k-ring-recovery",
        tasks=("RingInsertion-v0",),
        steps=4000,
        recovery_from=("cpu", 4000),
    ),
    # The same recovery data for the `cpu` profile's full 12000 steps (the 4000-step run grasped less often).
    "cpu-ring-recovery": replace(
        _CPU, name="cpu-ring-recovery", tasks=("RingInsertion-v0",), recovery_from=("cpu", 4000)
    ),
    # A second HG-DAgger iteration: that run's 12000-step checkpoint drives, on the demo layouts and on 60
    # new ones (seeds 1000-1059), with the expert also taking over at the grasp (a quarter of the unseen
    # rings were not picked); trained on all of it for the `cpu` profile's 12000 steps.
    "cpu-ring-dagger2": replace(
        _CPU,
        name="cpu-ring-dagger2",
        tasks=("RingInsertion-v0",),
        recovery_from=("cpu-ring-recovery", 12000),
        recovery_args=("--grasp", "--new-layouts", "1000", "60"),
    ),
    "cpu-pixels": _CPU_PIXELS,
    # cpu-pixels' QIL did not learn (reconstruction loss 0.65-0.93 over its last 1000 steps, ACT's L1 0.08):
    # there the prior head's loss on the collapsed latent's noise codes sends the observation encoder a 37x
    # larger gradient than the rest of the loss (results/prior_gradient_boxlid_pixels.md). This keeps 1% of it.
    # (0.01 is today's default with cameras.) ACT would get cpu-pixels' exact arguments: its run serves both.
    # Training seed 2 for both policies (`--seeds 2`; ACT's run goes to cpu-pixels' directory): the image
    # side of prior_weight's default rested on seed 1 alone.
    # Measured: seed 2 gave QIL 72%, ACT 44% (seed 1: 56, 42%).
    "cpu-pixels-prior-weight": replace(
        _CPU_PIXELS,
        name="cpu-pixels-prior-weight",
        qil_args=(*_QIL_VQ, "--policy.prior_weight=0.01"),
        train_seeds=(1, 2),
        act_from="cpu-pixels",
    ),
    "cpu-demo": _DEMO,
    "cpu-demo-pw1": replace(_DEMO, name="cpu-demo-pw1", qil_args=_QIL, act_from="cpu-demo"),
    # 1.0 stacked 20 points more than 0.01 on all three seeds while fitting the demos less closely: does the
    # prior head's pull on the encoder act as a regulariser? If so, more of it should stack more again.
    # Measured: 58, 74% against 1.0's 56, 86%, no more stacking (and a looser fit again).
    "cpu-demo-pw3": replace(
        _DEMO, name="cpu-demo-pw3", qil_args=(*_QIL_VQ, "--policy.prior_weight=3"), act_from="cpu-demo"
    ),
    # The issue asks whether the chunk size is why QIL falls short: `make demo`'s configuration with chunks of
    # 40 actions (2 s at 20 Hz, the ACT paper's horizon) instead of 20, against `cpu-demo-pw1` (QIL only).
    # Measured: 70, 42% against 56, 86% (seeds 2, 3), at 1.4x the step time: no gain, 20 stays.
    "cpu-demo-chunk40": _with_shared_arg(
        _DEMO, "--policy.chunk_size=20", "--policy.chunk_size=40", name="cpu-demo-chunk40", qil_args=_QIL
    ),
    # On the 30 demo layouts the policy stacks 30 / 30 and on unseen ones it misplaces the cube by 1-3 cm
    # (benchmarks/README, "Where StackCubes fails"): more regularisation, 3x ACT's dropout? Against `cpu-demo-pw1`.
    # Measured on seed 2: 12% stacked, cube grasped 72% (56 / 94% at 0.1); seed 3 was not run.
    "cpu-demo-dropout": replace(
        _DEMO, name="cpu-demo-dropout", qil_args=(*_QIL, "--policy.dropout=0.3"), act_from="cpu-demo"
    ),
    # 0.3 stacked 12% on seed 2 (56% at 0.1): does less than ACT's 0.1 place more precisely?
    # Measured: 88, 90% (seeds 2, 3) against 56, 86%; `make demo` now trains with dropout 0.
    "cpu-demo-dropout0": replace(
        _DEMO, name="cpu-demo-dropout0", qil_args=(*_QIL, "--policy.dropout=0"), act_from="cpu-demo"
    ),
    # Both policies without dropout (ACT first: `--policies act`), so QIL's 89% at 0 has a like-for-like ACT.
    "cpu-demo-nodropout": _with_shared_arg(_DEMO, *_NO_DROPOUT, name="cpu-demo-nodropout", qil_args=_QIL),
    # Dropout 0 on the `cpu` profile's weakest task, both policies, training seed 1 (the `cpu` run: QIL 22%,
    # ACT 26%): RingInsertion also fails on placement, where dropout 0 lifted `make demo`'s StackCubes.
    # Measured: QIL 12%, ACT 16%: worse for both (benchmarks/README, "Regularisation").
    "cpu-ring-nodropout": _with_shared_arg(_CPU, *_NO_DROPOUT, name="cpu-ring-nodropout", tasks=("RingInsertion-v0",)),
    # The same for StackCubes, where dropout 0 lifted `make demo`'s 3000-step configuration for both
    # policies (QIL 71 -> 89%, ACT 72 -> 81%): does it carry QIL past 95% at 12000 steps (84% at 0.1)?
    # Measured (seed 1): QIL 80% against 82% at 0.1: no. ACT 84% against 64%: level with QIL at 0.
    # Training seeds 2 and 3 (`--seeds N`, ACT first) ask whether "level at 0" holds beyond seed 1, on the
    # three seeds of the `cpu` table. Measured: QIL 80, 80, 84% (`prior`), ACT 84, 84, 74%: level (81 vs 81%).
    "cpu-stack-nodropout": _with_shared_arg(
        _CPU, *_NO_DROPOUT, name="cpu-stack-nodropout", tasks=("StackCubes-v0",), train_seeds=(1, 2, 3)
    ),
    # A decaying learning rate on RingInsertion, both policies, training seed 1 (the `cpu` run: QIL 22%, ACT
    # 26%). At the constant rate QIL's 4000-step checkpoint inserted 32% and its 12000-step one 22%
    # (`cpu-4k-ring`): do smaller late steps keep what the early ones found?
    # Measured: QIL 20 / 22% (prior / recent_actions), ACT 26%: no change (benchmarks/README).
    "cpu-ring-cosine": replace(
        _CPU, name="cpu-ring-cosine", tasks=("RingInsertion-v0",), shared_args=(*_CPU.shared_args, *_COSINE)
    ),
    # RingInsertion with the env's `object_offsets` (6 more environment_state dims): the red ring's offsets
    # from the grip site and from the peg's top. Both policies aim 7-12 mm off the peg on unseen layouts and
    # drift off its axis in the descent, where the expert corrects from exactly these differences; the
    # question is whether 30 layouts teach them a difference they are given better than one they must
    # compute from absolute poses. The `cpu` settings otherwise; compare with its training seeds 1 and 2.
    # Measured: seed 1 QIL 34 / 34% (22 / 18 without), ACT 38% (26); seed 2 QIL 26 / 24% (18 / 18 without),
    # ACT 28% (32): QIL's gain holds over both seeds (p 0.06 / 0.03), ACT's does not (p 0.45).
    "cpu-ring-relative": replace(
        _CPU, name="cpu-ring-relative", tasks=("RingInsertion-v0",), train_seeds=(1, 2), object_offsets=True
    ),
    # The two RingInsertion levers that each lifted QIL, together: the object offsets (`cpu-ring-relative`)
    # and one HG-DAgger iteration (`cpu-ring-recovery`: a 4000-step QIL checkpoint drives, the expert takes
    # over near the peg). Recoveries fixed the descent on the 30 demo layouts, not on new ones; the offsets
    # hand the policy the ring-to-peg difference the expert corrects from, so its corrections could carry to
    # new layouts. First the driver (QIL, seed 1, 4000 steps, with the offsets; also the offsets' effect at
    # 4000 steps, `cpu-4k-ring`: 32 / 32% without), then QIL on demos + its recoveries for 12000 steps, as
    # `cpu-ring-recovery` (28 / 34%) but with the offsets (`cpu-ring-relative` seed 1: 34 / 34%).
    # Measured: driver 40 / 40%; with its 84 recoveries 36 / 42% (9 / 8, 11 / 7 episodes against the offsets
    # alone): no gain measured, ring picked 70 / 68% (82%). One seed. Training seeds 2 and 3 and ACT (`--policies
    # act`) ask whether QIL's lead at 4000 steps holds. Measured over seeds 1-3: QIL 40, 32, 22% (both modes),
    # ACT 28, 26, 22%: QIL level or ahead on each seed, 28 / 19 episodes pooled (p 0.24).
    "cpu-4k-ring-relative": _RING_4K_RELATIVE,
    # The same with the env's `grip_pose` actions (the grip site's x, y, z, yaw and the gripper, solved to joint
    # targets by the env's IK, the experts' own) in place of joint targets. With the offsets, the pick's target
    # is the ring's position and the insertion's is the peg's minus the ring's offset from the grip site: linear
    # in the observation, where joint targets are those through the arm's inverse kinematics, which 30 layouts
    # sample sparsely; and 4.5 mm of clearance is 4.5 mm of the output, not a few mrad spread over 7 joints.
    # Measured (seeds 1, 2): QIL 24, 22% (40, 32% with joint targets; 8 / 21 episodes, p 0.02), ACT 24, 30%
    # (28, 26%; 17 / 17): no gain for either, and the aim on new layouts is no better (benchmarks/README).
    "cpu-4k-ring-grip-pose": replace(
        _RING_4K_RELATIVE,
        name="cpu-4k-ring-grip-pose",
        train_seeds=(1, 2),
        action_type="grip_pose",
    ),
    # The same with the env's `fine_offsets` beside the offsets: tanh(offset / 1 cm) of the ring's offsets from
    # the grip site and from the peg's top. Normalized by their spread over whole episodes, the offsets make
    # the peg's 4.5 mm of clearance a few hundredths of a unit; the fine ones make the last centimetre span
    # most of theirs. Asks whether the input's resolution is what the aim lacks (the fit is 4-6 mm off
    # sideways over the peg even on training frames). Measured (QIL seeds 1, 2): 8, 8% inserted (40, 32% without;
    # 1 / 17 and 1 / 13 episodes), ring picked 78, 78% (76, 82); on seed 2's demo layouts 21 of 30 held until the
    # time limit, most hovering over the peg, and the aim worse (6.0 vs 3.4 mm): the input's resolution is not
    # what the aim lacks (benchmarks/README). ACT seed 1: 8% (28% without; 3 / 13 episodes), ring picked 84%.
    "cpu-4k-ring-fine": replace(_RING_4K_RELATIVE, name="cpu-4k-ring-fine", train_seeds=(1, 2), fine_offsets=True),
    # The same demo layouts by the expert without its in-place re-aims over the peg (`align`, `align_low`: 8
    # near-still steps each, after which the demos' descent starts at a time the observation does not tell).
    # Asks whether those pauses are what holds the ring above the peg when the policy reacts to what it sees
    # (replanning every step, or the fine offsets: 21 of 30 held) and so what forces the averaged, drifting
    # execution. Measured (QIL seed 2, benchmarks/README): replanning, 4 rings hover at carry height instead
    # of 17 of 30 and 26 are lowered instead of 13, but none is inserted (1 with the pauses); averaged, 26%
    # inserted (32% with the pauses; 5 / 8 episodes), ring picked 76% (82). ACT seed 2: 28% (26), picked 82% (76).
    "cpu-4k-ring-nopause": replace(
        _RING_4K_RELATIVE, name="cpu-4k-ring-nopause", train_seeds=(2,), expert_pauses=False
    ),
    # `cpu-4k-ring-relative` trained on its 30 demos and 4 copies of each with the green and blue rings and
    # stands redrawn (150 episodes; the red ring's and stand's 30 layouts unchanged): both policies read the
    # distractors as much as the red ring and miss picks the expert makes regardless of them.
    # Measured (seeds 1, 2): ring picked QIL 94, 84% (76, 82 without), ACT 94, 68% (76, 76); inserted QIL 26,
    # 18% (40, 32), ACT 28, 14% (28, 26) (benchmarks/README).
    "cpu-4k-ring-copies": replace(
        _RING_4K_RELATIVE, name="cpu-4k-ring-copies", train_seeds=(1, 2), distractor_copies=4
    ),
    # The same with only the rings redrawn, the stands as recorded: were the stands' copies what cost QIL's
    # insertion, while the rings' gave the pick?
    # Measured (QIL seeds 1, 2): ring picked 96, 90% (76, 82 without copies), inserted 38, 16% (40, 32;
    # both rows redrawn: 26, 18).
    "cpu-4k-ring-ring-copies": replace(
        _RING_4K_RELATIVE,
        name="cpu-4k-ring-ring-copies",
        train_seeds=(1, 2),
        distractor_copies=4,
        redrawn_rows=("ring",),
    ),
    # `cpu-4k-ring-relative` trained on its 30 demos and 4 copies of each one's placing segment (the last ~53
    # of 146 frames: the ring within 3 cm of the red peg's axis, lifted), the same steps and batch: the fit
    # there is 4-6 mm off sideways on the training frames themselves, so is the placement under-sampled?
    # Measured (QIL seeds 1, 2): inserted 24, 14% (40, 32 without; p 0.009 pooled), ring picked 76, 76%.
    # ACT seed 1: inserted 20% (28 without), ring picked 80% (76).
    "cpu-4k-ring-placing": replace(_RING_4K_RELATIVE, name="cpu-4k-ring-placing", train_seeds=(1, 2), placing_copies=4),
    # `cpu-4k-ring-relative` trained on its 30 demos and 4 copies of each moved to a new layout of the red ring
    # (place and yaw) and the red stand (150 episodes; distractors as recorded): the pick fails and the aim
    # drifts where the 30 layouts leave gaps, and the expert's motion follows the two red objects alone.
    # Measured (seeds 1, 2): ring picked QIL 100, 90% (76, 82 without), ACT 96, 92% (76, 76); inserted QIL 50,
    # 30% (40, 32), ACT 30, 42% (28, 26) (benchmarks/README).
    "cpu-4k-ring-warp": _RING_4K_WARP,
    # `cpu-4k-ring-warp` for the `cpu` profile's 12000 steps (checkpoints at 4000 and 8000 too): longer training
    # fits the placing frames closer (fit_error: 5.2 -> 3.7 mm sideways for QIL) but over-fitted the 30 layouts'
    # aim before; with 150 layouts to fit, does it still? Measured (seeds 1, 2): inserted QIL 44, 40% (50, 30
    # at 4000 steps), ACT 52, 42% (30, 42); ring picked 98-100%.
    "cpu-ring-warp": replace(_RING_4K_WARP, name="cpu-ring-warp", steps=12000),
    # `cpu-4k-ring-warp` on demos by the expert that pinches the ring up to 15 mm off its centre along the finger
    # pads and aims from where it sits (`lerobot-panda-record --grasp-misses`), then the same 4 moved copies. In
    # `cpu-ring-warp`'s closed-loop episodes the ring reaches the peg 5.6-8.8 mm off the grip site (median),
    # where the plain expert's sits at most 6 mm off, and the hand does not make up for it (off the axis the
    # ring's way in 54-62% of them): do demos that show the aim from an off-centre pinch fix the entry?
    # Measured (QIL seed 1): inserted 38% in both latent modes (50% without the misses), ring picked 98%.
    # ring_failures: the hand now makes up for the ring's place in it (off the axis the ring's way in 10 of 32
    # failures, 21 of 24 without), but the pinch lands twice as far off (10-11 mm at the entry, 6 without).
    "cpu-4k-ring-grasp": replace(_RING_4K_WARP, name="cpu-4k-ring-grasp", grasp_misses=True),
    # `cpu-4k-ring-warp`'s 150 episodes whole, plus `cpu-4k-ring-grasp`'s 150 from the pinch on: the approach of
    # the plain expert, the aim from an off-centre pinch of the grasp-miss one. Measured (QIL seed 1): inserted
    # 14% (50 without the segments), ring picked 74%: the segments' first frames close the fingers off-centre,
    # and where the ring is not picked the hand closed 18.8 mm off its centre (median).
    "cpu-4k-ring-pinch": replace(
        _RING_4K_WARP, name="cpu-4k-ring-pinch", pinch_segments_from=("cpu-4k-ring-grasp", "pinch")
    ),
    # The same with the segments from the lift on (the ring held in the air): the closing only as the plain
    # expert shows it. Measured (seeds 1, 2): inserted QIL 74, 42% in both latent modes (50, 30 without the
    # segments; 34 / 16 episodes pooled, p 0.015), ACT 50, 34% (30, 42); ring picked QIL 92, 84%. The hand makes
    # up for the ring's place (off the axis its way in 13-22% of the episodes, 56-59% without). Seed 3: QIL
    # 38%, ACT 60%, so over three seeds QIL 51 +- 20, ACT 48 +- 13 (41 / 36 episodes, p 0.65): level.
    "cpu-4k-ring-lift": _RING_4K_LIFT,
    "cpu-4k-ring-retry": _RING_4K_RETRY,
    "cpu-4k-ring-retry-unstick": _RING_4K_RETRY_UNSTICK,
    # `cpu-4k-ring-lift` for the `cpu` profile's 12000 steps: the remaining misses enter a couple of mm beyond the
    # 4.5 mm clearance, and longer training fitted the placing frames closer before (fit_error 5.2 -> 3.7 mm);
    # does it now that the hand makes up for the ring's place in it? Measured (seed 1): inserted QIL 64 / 66%
    # (74 at 4000 steps), ACT 74% (50); ring picked 96, 100%. QIL vs ACT 6 / 11 episodes (p 0.33). QIL's own
    # pinch loosens with the longer training (first closed 10.9 mm off the ring's centre, 5.4 at 4000 steps).
    # Seed 2: does QIL's 4000-step peak on seed 1 (74, 60, 64% at 4000, 8000, 12000) repeat? Measured: no; QIL
    # 42, 66, 54%, ACT 34, 32, 60%, and QIL's pinch stays tight (5.1 mm). Seeds 1, 2: QIL 59 +- 7, ACT 67 +- 10.
    # Seed 3: QIL 62%, ACT 48%, so over three seeds QIL 60 +- 5, ACT 61 +- 13 (27 / 28 episodes, p 1): level;
    # its checkpoints QIL 38, 68, 62%, ACT 60, 30, 48%: no best length repeats across the seeds.
    "cpu-ring-lift": replace(_RING_4K_LIFT, name="cpu-ring-lift", steps=12000, train_seeds=(1, 2, 3)),
    # `cpu-ring-lift` with its moved copies verified in the simulator (`verify_copies`): 7 of its 120 copies,
    # played open loop, miss the peg (all 4 of demo 17's; replay_check.py), so the policies learn a few misses;
    # redrawn, they learn none. Does that lift the insertion from 60%? Measured (seed 1): inserted QIL 44 / 46%
    # (64 / 66 on the unverified copies; 5 / 15 episodes, p 0.041), ACT 54% (74; 2 / 12, p 0.013), ring picked
    # 98, 100%. Seeds 1-3: QIL 44, 52, 70% (64, 54, 62 unverified), ACT 54, 46, 50% (74, 60, 48); QIL 55 +- 13
    # against 60 +- 5, ACT 50 +- 4 against 61 +- 13: no lift. The check redrew 24 layouts, which changes every
    # draw after them too.
    "cpu-ring-lift-verified": replace(
        _RING_4K_LIFT, name="cpu-ring-lift-verified", steps=12000, train_seeds=(1, 2, 3), verify_copies=True
    ),
    # `cpu-ring-lift-verified` at 4000 steps with chunks of 10 actions instead of 20 (5 executed open loop in
    # the chunked variant). Ensembled, the executed action averages the chunks of the last `chunk_size` steps
    # almost equally (coeff 0.01), so a correction seen over the peg reaches the arm about half a chunk late;
    # RingInsertion's stuck rings come down beside the peg without re-centring. Does a shorter window insert
    # more? Baseline: the same profile's 4000-step checkpoints (`cpu-ring-lift-verified@4000`). Measured (QIL
    # seed 1; seeds 2, 3 not run after it): inserted 14% against 58% (0 / 22 episodes), ring picked 76 vs 94%: no.
    "cpu-4k-ring-lift-verified-chunk10": _with_chunk(
        _RING_4K_LIFT, 10, name="cpu-4k-ring-lift-verified-chunk10", verify_copies=True, train_seeds=(1,)
    ),
    # The same with chunks of 40 (2 s, the ACT paper's horizon; 20 executed open loop in the chunked variant).
    # Measured (QIL seeds 1-3): inserted 54, 72, 36% against 58, 30, 30% (44 / 22 episodes pooled, p 0.009), ring
    # picked 82, 92, 74%. ACT: 54, 50, 56% against 50, 74, 46% (19 / 24, p 0.54), picked 80, 76, 76%: QIL gains
    # from the longer chunk and ACT does not; at chunk 40 the two are level (25 / 24 episodes).
    "cpu-4k-ring-lift-verified-chunk40": _with_chunk(
        _RING_4K_LIFT, 40, name="cpu-4k-ring-lift-verified-chunk40", verify_copies=True
    ),
    # That profile trained on to 12000 steps, each run from its 4000-step checkpoint: does the lead over chunks of
    # 20 hold at the budget where they reach 55 +- 13% (`cpu-ring-lift-verified`)? Measured (QIL seed 1):
    # inserted 54 / 72 / 78% at 4000 / 8000 / 12000 steps against 58 / 46 / 44 (22 / 5 episodes at 12000,
    # p 0.0015), ring picked 98%. Seeds 2, 3 and ACT not run yet.
    "cpu-ring-lift-verified-chunk40": _with_chunk(
        _RING_4K_LIFT,
        40,
        name="cpu-ring-lift-verified-chunk40",
        verify_copies=True,
        steps=12000,
        continues="cpu-4k-ring-lift-verified-chunk40",
    ),
    # `cpu-ring-warp` with 12 moved copies of each demo (390 layouts) instead of 4: the aim over the peg is off
    # by a steady amount per layout (correction_gain: 3-9 mm at 4000 steps, 2.9-3.5 mm at 12000), the sign of an
    # interpolation between too few layouts; do more layouts shrink it and lift the insertion? Measured
    # (seed 1): inserted 42% `prior`, 36% `recent_actions` (44% with 4 copies; 8 / 9 episodes), picked 100%: no.
    "cpu-ring-warp12": replace(
        _RING_4K_RELATIVE, name="cpu-ring-warp12", steps=12000, train_seeds=(1,), warp_copies=12
    ),
    # One HG-DAgger iteration on top of the moved copies: `cpu-4k-ring-warp`'s QIL seed-1 checkpoint (ring
    # picked 100%, inserted 50%) drives on the 30 demo layouts and 30 new ones, the expert takes over near the
    # peg, and the recoveries join the 150 episodes it was trained on; the same 4000 steps. The copies fixed
    # the pick and recoveries fixed the descent on the layouts they came from: do the two add up? Measured
    # (QIL seeds 1, 2): inserted 48, 42% (50, 30 with the copies alone), ring picked 86, 76% (100, 90): no.
    "cpu-4k-ring-warp-recovery": replace(
        _RING_4K_RELATIVE,
        name="cpu-4k-ring-warp-recovery",
        train_seeds=(1, 2),
        recovery_from=("cpu-4k-ring-warp", 4000),
        recovery_args=("--new-layouts", "1000", "30"),
    ),
    # `cpu-4k-ring-relative` with a wider transformer for both policies (dim_model 256, 8 heads, feed-forward
    # 1024; layers unchanged): the one size knob never varied on this CPU, asked whether the aim on new layouts
    # is limited by capacity. Measured (seed 1): QIL 24% (40% at 128; 7 / 15 episodes, p 0.13), ACT 4% (28%;
    # 2 / 14, p 0.004), 464 and 477 ms/step: neither gains.
    "cpu-4k-ring-wide": replace(
        _RING_4K_RELATIVE,
        name="cpu-4k-ring-wide",
        train_seeds=(1,),
        shared_args=_replace_args(
            _SMALL,
            {
                "--policy.dim_model=128": "--policy.dim_model=256",
                "--policy.n_heads=4": "--policy.n_heads=8",
                "--policy.dim_feedforward=512": "--policy.dim_feedforward=1024",
            },
        ),
    ),
    # `cpu-4k-ring-relative` with the env's `sort_distractors`: the green and blue rings (and stands) listed by
    # position, not colour. The 36 RingInsertion runs before it missed the pick on the same 10 of the 50
    # evaluation layouts, 7 of them the ring arrangement 3 of the 30 demos show; swapping the green and blue
    # rings in the observation alone (`ring_arrangements.py --arrangement 1 0 2 --checkpoint ...`) made them pick
    # there. By position, 9 arrangements matter where by colour the demos had to cover 36.
    # Measured (seeds 1, 2): QIL 22, 36% (40, 32 by colour), ACT 24, 26% (28, 26); ring picked 170 / 200 episodes
    # against 155: the pick gains a little, success does not, and seed 1 still misses most of those layouts.
    "cpu-4k-ring-sorted": replace(
        _RING_4K_RELATIVE,
        name="cpu-4k-ring-sorted",
        train_seeds=(1, 2),
        sort_distractors=True,
    ),
    # `cpu-4k-ring-relative` with demos by the perturbed expert (`lerobot-panda-record --perturb-waypoints`):
    # on the same 30 layouts it misses the hover above the ring and its two points over the peg by up to 3, 3
    # and 1.5 cm and corrects in the next phase, so the demos show the two corrections the policies never make
    # (a hand 2 cm off the ring, a ring 1 cm off the peg's axis); DART's idea without noise in the contacts.
    # Measured (seeds 1, 2): QIL 26, 30% (40, 32% on the plain demos; 13 / 21 episodes), ACT 22, 24% (28, 26%):
    # no gain for either (benchmarks/README).
    "cpu-4k-ring-perturbed": replace(
        _RING_4K_RELATIVE,
        name="cpu-4k-ring-perturbed",
        train_seeds=(1, 2),
        perturb_waypoints=True,
    ),
    # `cpu-4k-ring-relative` on another 30 consecutive demo seeds, 1171-1200, the window of seeds 0-2999 with
    # the most layouts in the corner where the pick fails (`pick_coverage.py`: the red ring in the middle
    # slot, y < 0.15 m, yaw < 0; 7 of these 30 against 2 of seeds 0-29; each ring arrangement 3-7 times):
    # do the rings not picked there follow the demos' coverage? Evaluated on the same 50 seeds. Measured (QIL,
    # seed 1): 4 of the 7 corner layouts missed (7 on seeds 0-29), 12 of the other 43 (5); success 20% (40%).
    # ACT seed 1: 3 of 7 (7), 9 of 43 (5); success 16% (28%).
    "cpu-4k-ring-corner": replace(
        _RING_4K_RELATIVE,
        name="cpu-4k-ring-corner",
        train_seeds=(1,),
        demo_seed=1171,
    ),
    # `cpu-4k-ring-relative` on 30 demo seeds of 0-2999 chosen to lie near every layout
    # (`spread_demos.py`: greedy k-medoids on the red ring's and stand's poses): the 50 evaluation layouts lie
    # 1.23 jitter units from their nearest demo (median; max 1.74) against 1.36 (2.35) for seeds 0-29 and
    # 1.11 (1.56) for seeds 0-99. Does the pick follow that coverage rather than the number of demos?
    # Measured (seeds 1, 2): QIL 30, 20% (40, 32% on seeds 0-29), ACT 20, 18% (28, 26%), ring picked 138 of 200
    # episodes (155): no; the corner is missed as before (benchmarks/README).
    "cpu-4k-ring-spread": replace(
        _RING_4K_RELATIVE,
        name="cpu-4k-ring-spread",
        train_seeds=(1, 2),
        demo_seeds=SPREAD_DEMO_SEEDS,
    ),
    # `cpu-4k-ring-relative` at dropout 0.2 for both policies. Dropout 0 cost both policies on RingInsertion at
    # 12000 steps (`cpu-ring-nodropout`) and at `make demo`'s 3000 (`cpu-demo-relative-all`), where it lifted
    # StackCubes: does the ring want more than ACT's 0.1? Training seed 1 (QIL 40%, ACT 28% at 0.1).
    # Measured: QIL 12%, ACT 16%: worse for both (benchmarks/README, "One configuration for the whole suite").
    "cpu-4k-ring-dropout02": _with_shared_arg(
        _RING_4K_RELATIVE,
        "--policy.dropout=0.1",
        "--policy.dropout=0.2",
        name="cpu-4k-ring-dropout02",
        train_seeds=(1,),
    ),
    "cpu-ring-relative-recovery": _RING_RELATIVE_RECOVERY,
    # `cpu-ring-relative-recovery` with its demos three times over beside its recovery episodes (here 78, 13140
    # + 3276 frames): the recoveries fixed the descent on the demo layouts but, at 45% of the frames, cost the
    # grasp (ring picked 70 / 68% against 82%). Do the demos, sampled as often as the grasp needs, keep both?
    # Measured (QIL seed 1): inserted 38 / 38%, ring picked 78%: the grasp back, the insertion level (36 / 42%).
    "cpu-ring-relative-recovery-demos3": replace(
        _RING_RELATIVE_RECOVERY, name="cpu-ring-relative-recovery-demos3", demo_repeats=3
    ),
    # The `cpu` table's settings with the env's `object_offsets` (the question of the two profiles above and
    # below at the table's 12000 steps and dropout 0.1): StackCubes and BoxLid here, RingInsertion's runs
    # pooled from `cpu-ring-relative`.
    # Measured, StackCubes seed 1: QIL 88 / 88% (82 without), ACT 88% (64): level, short of 95%.
    # BoxLid seed 1: 100% for both (as without). The env's default stays off (benchmarks/README).
    "cpu-relative": replace(
        _CPU, name="cpu-relative", tasks=TASKS[:2], object_offsets=True, seeds_from=("cpu-ring-relative",)
    ),
    # The two StackCubes levers that each lifted `make demo`'s 3000-step configuration, together at the
    # `cpu` table's 12000 steps: dropout 0 (`cpu-stack-nodropout`: QIL 80%, ACT 84% on seed 1) and the
    # object offsets (`cpu-relative`: 88 / 88%). Does QIL reach 95% on StackCubes at the table's length?
    # Measured (seed 1): QIL 90 / 90%, ACT 92%: level, no gain over the offsets alone, short of 95%.
    # The `cpu` table's StackCubes configuration (12000 steps, dropout 0.1, no object offsets) on the 30 demos
    # plus 4 moved copies of each: the copies stacked every episode at `make demo`'s 3000 steps with and
    # without the offsets (`cpu-demo-relative-warp`, `cpu-demo-warp`); do they lift the table's own setting
    # (seed 1: QIL 82 / 82%, ACT 64%) to 95%? Measured (seed 1): QIL 100 / 100%, ACT 100% (9 / 0 and 18 / 0
    # episodes); ACT's step time is not comparable (a `make test` ran beside it). Seeds 2 and 3 make it three
    # seeds, as the `cpu` table's StackCubes row. Seed 2: QIL 100 / 100% (84), ACT 100% (84); 8 / 0 each.
    "cpu-stack-warp": replace(
        _CPU, name="cpu-stack-warp", tasks=("StackCubes-v0",), warp_copies=4, train_seeds=(1, 2, 3)
    ),
    "cpu-stack-relative-nodropout": _with_shared_arg(
        _CPU, *_NO_DROPOUT, name="cpu-stack-relative-nodropout", tasks=("StackCubes-v0",), object_offsets=True
    ),
    # `make demo`'s configuration (StackCubes, 3000 steps, dropout 0) with the env's `object_offsets`: the red
    # cube's offsets from the grip site and from its stacked pose. Without them, policies trained on
    # 30 layouts misplace the cube by 1-3 cm on new ones. Training seeds 2 and 3, as `cpu-demo-nodropout`
    # (ACT 86, 76%) and `cpu-demo-dropout0` (QIL 88, 90%).
    # Seed 1 added: does QIL's 95% hold over three training seeds? Measured: QIL 92%, ACT 96% (0 / 2 episodes),
    # so over seeds 1-3 QIL 94 +- 2, ACT 94 +- 3 (4 / 4 episodes, p 1): level, one point short of 95.
    "cpu-demo-relative": _with_shared_arg(
        _DEMO, *_NO_DROPOUT, name="cpu-demo-relative", qil_args=_QIL, object_offsets=True, train_seeds=(1, 2, 3)
    ),
    # `cpu-demo-relative` plus 4 copies of each demo moved to new layouts of the two cubes
    # (lerobot-panda-move-demos): its failures are cubes grasped and set down off the green one, the placement
    # 30 layouts under-cover, which 100 demos fixed for ACT (96%). Do moved copies of the 30 do the same?
    # Measured (seeds 1-3): QIL 100, 100, 100% in both modes (92, 96, 94 without), ACT 100, 100, 100% (96, 90, 96):
    # all 300 episodes stacked.
    "cpu-demo-relative-warp": _with_shared_arg(
        _DEMO,
        *_NO_DROPOUT,
        name="cpu-demo-relative-warp",
        qil_args=_QIL,
        object_offsets=True,
        train_seeds=(1, 2, 3),
        warp_copies=4,
    ),
    # The moved copies without the object offsets (`make demo`'s configuration at dropout 0 otherwise, training
    # seeds 2 and 3 as `cpu-demo-dropout0`, QIL 88, 90%, and `cpu-demo-nodropout`, ACT 86, 76%): is the cover of
    # the layouts enough, or do the copies need the offsets beside them? Measured: QIL 100, 100%, ACT 100, 100%:
    # the cover is enough.
    "cpu-demo-warp": _with_shared_arg(_DEMO, *_NO_DROPOUT, name="cpu-demo-warp", qil_args=_QIL, warp_copies=4),
    # `cpu-demo-relative` (the best StackCubes configuration measured: QIL 94 +- 2) on the other two tasks,
    # StackCubes pooled from it: the configuration a user copies, measured on the whole suite. Training seed 2.
    # Measured: BoxLid 100% for both; RingInsertion QIL 14%, ACT 18% (`cpu-4k-ring-relative` seed 2: 32, 26%).
    # RingInsertion's seed 1, later: QIL 20%, ACT 24% (40, 28%); BoxLid's seed 1: 100% for both.
    "cpu-demo-relative-all": _with_shared_arg(
        _DEMO,
        *_NO_DROPOUT,
        name="cpu-demo-relative-all",
        tasks=TASKS[1:],
        train_seeds=(1, 2),
        qil_args=_QIL,
        object_offsets=True,
        seeds_from=("cpu-demo-relative",),
    ),
    "gpu": Profile(
        name="gpu",
        tasks=("StackCubes-v0",),
        obs_type="pixels_agent_pos",
        shared_args=(
            _NORMALIZE_ENV,
            "--policy.chunk_size=50",
            "--policy.n_action_steps=25",
            "--policy.optimizer_lr=1e-4",
            "--policy.optimizer_lr_backbone=1e-5",
            "--policy.pretrained_backbone_weights=null",
        ),
        qil_args=_QIL_VQ,  # today's defaults
        steps=2000,
        batch_size=32,
        train_seeds=(1,),
        image_size=(128, 128),
        device="cuda",
        eval_episodes=20,
    ),
}
