"""`ros2 bag reindex`: rebuild metadata.yaml from the bag's files, repairing unfinished ones.

A file without a summary (the recorder was killed) is rewritten from its complete records:
the messages of every complete chunk, then a fresh rosbag2 Metadata record, summary,
Statistics and indexes. The rewrite goes to a temporary file that replaces the original only
when complete. metadata.yaml is then written from what the files hold, as rosbag2's
reindexer does.
"""

from __future__ import annotations

import contextlib
import os

from fxtsmc_bag import layout
from fxtsmc_bag.storage import BagWriter, McapContents, open_bag, save_metadata_file


def rewrite_complete(contents: McapContents, folder: str, ros_distro: str) -> None:
    """Replace an unfinished MCAP file by a finished one holding its complete records."""
    temporary = os.path.basename(contents.path) + ".reindex.tmp"
    with contextlib.suppress(FileNotFoundError):  # left by an interrupted reindex
        os.remove(os.path.join(folder, temporary))
    writer = BagWriter(folder, file_name=temporary, new_folder=False, ros_distro=ros_distro)
    for channel in sorted(contents.channels.values(), key=lambda c: c.id):
        writer.add_topic(contents.topic_info(channel))
    for message in contents.scanned_messages:
        writer.write(contents.channels[message.channel_id].topic, message.data,
                     message.log_time, message.publish_time)
    writer.close(write_metadata_file=False)
    os.replace(os.path.join(folder, writer.file_name), contents.path)


def reindex(folder: str) -> str:
    """Repair and re-describe the bag in `folder`; a report of what was done."""
    bag = open_bag(folder, require_complete=False, use_metadata_file=False)
    if os.path.isfile(folder):
        folder = bag.folder
    report = []
    ros_distro = bag.ros_distro or layout.ROS_DISTRO
    for contents in bag.files:
        name = os.path.basename(contents.path)
        if contents.complete:
            report.append(f"{name}: complete, {contents.message_count} messages")
            continue
        size = os.path.getsize(contents.path)
        rewrite_complete(contents, folder, ros_distro)
        report.append(f"{name}: unfinished; recovered {contents.message_count} messages from "
                      f"{contents.chunk_count} complete chunks ({contents.good_bytes} of {size} "
                      f"bytes readable), summary and indexes rebuilt")
    bag = open_bag(folder, use_metadata_file=False)
    save_metadata_file(folder, bag.information())
    report.append(f"{layout.METADATA_FILE} written: {bag.message_count} messages, "
                  f"{len(bag.topics)} topics")
    return "\n".join(report)
