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
