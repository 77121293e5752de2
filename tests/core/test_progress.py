import io

from tqdm.auto import tqdm

from tasksuccess.core.progress import PlainProgress, progress_bar


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_off_a_terminal_a_bar_prints_a_few_plain_lines():
    log = io.StringIO()
    for _ in progress_bar(range(400), desc="training fcn", unit="epoch", file=log):
        pass
    lines = log.getvalue().splitlines()
    assert 2 <= len(lines) <= 5 and "\r" not in log.getvalue()
    assert lines[-1].startswith("training fcn: 400/400 epoch (100%)")


def test_work_that_stops_early_still_reports_where_it_stopped():
    log = io.StringIO()
    bar = progress_bar(range(40), desc="training", unit="epoch", file=log)
    for epoch in bar:
        bar.set_postfix({"val_loss": "0.250"})
        if epoch == 9:
            break
    bar.close()
    assert log.getvalue().splitlines()[-1].startswith("training: 10/40 epoch (25%)")
    assert "val_loss=0.250" in log.getvalue()


def test_a_terminal_gets_a_live_bar_and_disabled_bars_print_nothing():
    assert isinstance(progress_bar(range(3), file=Terminal()), tqdm)
    assert not isinstance(progress_bar(range(3), file=Terminal()), PlainProgress)
    log = io.StringIO()
    for _ in progress_bar(range(3), enabled=False, file=log):
        pass
    assert log.getvalue() == ""


def test_a_resumed_bar_counts_the_work_done_before():
    log = io.StringIO()
    with progress_bar(total=8, desc="Cells", unit="cell", file=log, initial=2) as bar:
        for _ in range(6):
            bar.update(1)
    lines = log.getvalue().splitlines()
    # A line per quarter of the work not yet reported (the first quarter was done before), then the end.
    assert [line.split(",")[0] for line in lines] == ["Cells: 4/8 cell (50%)", "Cells: 6/8 cell (75%)",
                                                      "Cells: 8/8 cell (100%)"]
    terminal = Terminal()
    with progress_bar(total=8, desc="Cells", file=terminal, initial=6) as bar:
        assert bar.n == 6
