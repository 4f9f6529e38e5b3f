"""Options shared by verbs that read the fluent table and split its videos."""

from ..datasets import PAPER_TRAIN_VIDEOS, load_table, paper_split, parse_video_list
from .options import integer


def add_data_args(p, split=True):
    p.add_argument("--data", metavar="TABLE.dat",
                   help="fluent table in SVMrank format (default: the bundled real data)")
    if split:
        p.add_argument("--n-train", type=integer(1), default=PAPER_TRAIN_VIDEOS, metavar="N",
                       help="train on the first N videos, test on the rest (default: the "
                            "paper's 30/15)")
        p.add_argument("--train-videos", metavar="LIST",
                       help="explicit training videos, e.g. 1-20,25 (overrides --n-train)")
        p.add_argument("--test-videos", metavar="LIST",
                       help="explicit test videos (default: all others)")


def load_data(args):
    return load_table(getattr(args, "data", None))


def held_out_videos(args, table, trained_on):
    """``--test-videos`` if given, else every video of the table a model was not trained on."""
    from ..errors import DataError

    if getattr(args, "test_videos", None):
        return parse_video_list(args.test_videos, table)
    seen = {int(v) for v in trained_on}
    test = [v for v in table.video_ids() if v not in seen]
    if not test:
        raise DataError("no held-out videos: the model was trained on every video of the "
                        "table (give --test-videos)")
    return test


def split_from_args(args, table):
    """(train, test) videos of ``--train-videos``/``--n-train`` and ``--test-videos``; a
    DataError if a video is in both."""
    from ..errors import DataError

    if getattr(args, "train_videos", None):
        train = parse_video_list(args.train_videos, table)
        test = (parse_video_list(args.test_videos, table) if args.test_videos
                else [v for v in table.video_ids() if v not in train])
    else:
        train, test = paper_split(table, args.n_train)
        if getattr(args, "test_videos", None):
            test = parse_video_list(args.test_videos, table)
    both = sorted(set(train) & set(test))
    if both:
        raise DataError(f"video(s) {both[:5]}{' ...' if len(both) > 5 else ''} are both "
                        "training and test videos")
    return train, test


# -- models by path ------------------------------------------------------------------------
BUNDLED = "bundled"     # the word that names the bundled default models instead of a file


def add_model_args(p, utility=True):
    """--utility FILE and --operators FILE: by default the files `learn` and `operators
    learn` write; the word `bundled` names the default models learned on the bundled data."""
    from .common import OPERATORS_FILE, UTILITY_FILE

    if utility:
        p.add_argument("--utility", metavar="FILE|bundled",
                       help=f"the utility model (default: {UTILITY_FILE} if it exists and no "
                            "other data is given, else the default utility learned on the "
                            "data; 'bundled': the bundled default)")
    p.add_argument("--operators", metavar="FILE|bundled",
                   help=f"the operator model (default: {OPERATORS_FILE} if it exists and no "
                        "other data is given, else the default operators learned on the "
                        "data; 'bundled': the bundled default)")


def _other_data(args):
    """The options that say which data and split to learn from, where the user gave one."""
    given = [f"--{k.replace('_', '-')}" for k in ("data", "train_videos", "test_videos",
                                                   "actions")
             if getattr(args, k, None)]
    if getattr(args, "n_train", PAPER_TRAIN_VIDEOS) != PAPER_TRAIN_VIDEOS:
        given.append("--n-train")
    if getattr(args, "no_labels", False):
        given.append("--no-labels")
    return given


def models_from_args(args, table, labels, seed=0, utility=True):
    """(utility or None, operators, {kind: source}): the files named by --utility /
    --operators; else the default files (``common.UTILITY_FILE``, ``OPERATORS_FILE``) when
    they exist and no other data or split is given; else the default models learned on the
    data (``domain.bundled.learn_models``), said in one line on stderr."""
    from ..domain.bundled import bundled_models, learn_models
    from ..operators import load_operators
    from ..utility import load_utility
    from .common import OPERATORS_FILE, UTILITY_FILE, note

    other = _other_data(args)
    kinds = (("utility", UTILITY_FILE, load_utility, "learn"),) if utility else ()
    kinds += (("operators", OPERATORS_FILE, load_operators, "operators learn"),)
    models, sources, missing = {}, {}, []
    for kind, default, load, verb in kinds:
        named = getattr(args, kind, None)
        if named == BUNDLED:
            models[kind] = bundled_models(seed)[0 if kind == "utility" else 1]
            sources[kind] = "the bundled default (learned on the bundled data's paper split)"
        elif named:
            models[kind], sources[kind] = load(named), str(named)
        elif default.exists() and not other:
            models[kind], sources[kind] = load(default), str(default)
        else:
            missing.append((kind, default, verb))
    if missing:
        train, _ = split_from_args(args, table)
        learned = learn_models(table, train, labels, seed)
        for kind, _, _ in missing:
            models[kind] = getattr(learned, kind)
            sources[kind] = learned.source
        what = " and ".join(k for k, _, _ in missing)
        why = (f"{' '.join(other)} given" if other else
               "no " + ", ".join(f"{d} (`deductive-fold {v}` writes it)" for _, d, v in missing))
        note(args, f"using the default {what} {learned.source} ({why})")
    return models.get("utility"), models["operators"], sources
