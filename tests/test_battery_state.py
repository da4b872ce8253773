"""The battery on the standard ROS 2 topic ``/battery_state`` (``sensor_msgs/msg/BatteryState``),
decoded by an independent CDR decoder (``mcap_ros2``) from the schema the log carries."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import vdrone

mcap_reader = pytest.importorskip("mcap.reader")
mcap_ros2_decoder = pytest.importorskip("mcap_ros2.decoder")


def test_battery_state_topic_matches_the_record(tmp_path: Path) -> None:
    path = tmp_path / "f.mcap"
    cfg = vdrone.preset("paper")
    flight = vdrone.simulate(cfg, duration=1.0, mcap=path)
    with open(path, "rb") as fh:
        reader = mcap_reader.make_reader(
            fh, decoder_factories=[mcap_ros2_decoder.DecoderFactory()])
        msgs = list(reader.iter_decoded_messages(topics=["/battery_state"]))
    assert len(msgs) == len(flight) == 100
    capacity = float(cfg["battery"]["capacity_ah"])
    cells = int(cfg["battery"]["cells"])
    f32 = np.float32
    for i, (schema, channel, message, m) in enumerate(msgs):
        assert schema.name == "sensor_msgs/msg/BatteryState"
        assert channel.message_encoding == "cdr"
        assert message.log_time == round(flight.t[i] * 1e9)
        assert m.header.frame_id == "base_link"
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == message.log_time
        assert f32(m.voltage) == f32(flight.battery_voltage[i])
        assert f32(m.current) == f32(-flight.battery_current[i])  # ROS: negative discharging
        assert f32(m.temperature) == f32(flight.battery_temperature[i])
        assert f32(m.percentage) == f32(flight.soc[i])
        assert f32(m.charge) == f32(flight.soc[i] * capacity)
        assert f32(m.capacity) == f32(capacity) == f32(m.design_capacity)
        assert m.power_supply_status == 2  # DISCHARGING
        assert m.power_supply_technology == 3  # LIPO
        assert m.present is True
        assert len(m.cell_voltage) == cells and all(math.isnan(v) for v in m.cell_voltage)
        assert len(m.cell_temperature) == cells
        assert m.location == "" and m.serial_number == ""
    # the log still reads back bit for bit (the new topic is not part of the record)
    back = vdrone.read_mcap(path)
    assert back.equals(flight)
