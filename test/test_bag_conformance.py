"""squeal_ros.bag.iter_messages against the official MCAP conformance suite
(foxglove/mcap tests/conformance/data).

The suite lives beside the repository, in ``../shared/mcap-conformance`` from its root
(its README says how to compare); the test is skipped only where that folder is absent,
as in a user's clone without it.
"""

import json
from pathlib import Path

import pytest

from squeal_ros.bag import iter_messages

SUITE = Path(__file__).resolve().parents[1].parent / "shared" / "mcap-conformance"
FILES = sorted(SUITE.glob("*/*.mcap"))


def expected_messages(listing: Path) -> list[tuple]:
    """(topic, sequence, log_time, publish_time, data) of every Message record the .json lists,
    in file order."""
    records = [
        (record["type"], dict(record["fields"]))
        for record in json.loads(listing.read_text())["records"]
    ]
    topics = {fields["id"]: fields["topic"] for kind, fields in records if kind == "Channel"}
    return [
        (
            topics[fields["channel_id"]],
            int(fields["sequence"]),
            int(fields["log_time"]),
            int(fields["publish_time"]),
            bytes(int(byte) for byte in fields["data"]),
        )
        for kind, fields in records
        if kind == "Message"
    ]


@pytest.mark.skipif(not FILES, reason=f"the MCAP conformance suite is not at {SUITE}")
def test_every_conformance_file_yields_exactly_its_message_records():
    # six groups: NoData, OneAttachment, OneMessage, OneMetadata, OneSchemalessMessage, TenMessages
    assert len(FILES) == 416
    wrong = [
        path.name
        for path in FILES
        if [tuple(m) for m in iter_messages(path)] != expected_messages(path.with_suffix(".json"))
    ]
    assert not wrong, f"{len(wrong)} of {len(FILES)} files differ, e.g. {wrong[:5]}"
    assert (
        sum(len(expected_messages(path.with_suffix(".json"))) for path in FILES) > 1000
    )  # not all empty
