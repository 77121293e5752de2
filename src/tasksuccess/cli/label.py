"""`tasksuccess label`: the labelling page on this machine, writing labels.csv as the user marks."""

from __future__ import annotations

import argparse

from tasksuccess.cli.common import whole_number


def label(args: argparse.Namespace) -> None:
    from tasksuccess.label.server import LabelServer

    with LabelServer(args.folder, model=args.model, port=args.port, format=args.format,
                     reorganise_into=args.reorganise) as server:
        folder = server.label_folder
        print(f"labelling {len(folder.entries)} demos in {folder.folder} ({folder.format})"
              + (f" with {server.page.classifier.display_name}'s suggestions, the episodes it is least sure of "
                 "first" if args.model else ""))
        if folder.read_only:
            print(f"read-only: {folder.read_only}")
        print(f"open {server.url} in a browser; Ctrl-C stops", flush=True)
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            print("stopped; the labels were saved as they were marked")


def add_command(commands) -> None:
    label_parser = commands.add_parser("label", help="a web page on this machine for marking where success starts in "
                                                     "each demo; writes labels.csv as you mark")
    label_parser.add_argument("folder", help="the folder of demos: videos, or one folder of frames per demo")
    label_parser.add_argument("--model", metavar="RUN", help="a trained model whose P(success) curve and first "
                                                            "success frame the page shows as a suggestion; the "
                                                            "unlabelled episodes it is least sure of are listed first")
    label_parser.add_argument("--port", type=whole_number(0, 65535), default=0,
                              help="port on 127.0.0.1 (default: a free one, printed)")
    label_parser.add_argument("--reorganise", metavar="OUT", help="also copy each labelled folder of frames into the "
                                                                   "Kitchen layout in OUT (<demo>/Non-success, Success)")
    from tasksuccess.demos import format_names

    label_parser.add_argument("--format", default="auto", choices=["auto", *format_names()],
                              help="data format of the demos (default: auto, detected from what is on disk)")
    label_parser.set_defaults(handler=label)
