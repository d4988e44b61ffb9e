"""validate.sensors: the sensors the replay adds, where each sits in a row, and the views of
their columns."""

import numpy as np

from validate.mujoco_model import replay_model
from validate.sensors import SensorLayout, sensor_columns, sensor_plan


def test_every_planned_sensor_is_in_the_replay_model_in_order():
    model = replay_model()
    layout = SensorLayout.of(model)
    names = [s[0] for s in sensor_plan()]
    assert list(layout.slices) == names and layout.width == model.nsensordata
    assert layout.columns(["qpos_root_x", "qpos_root_z"]).tolist() == [0, 1]
    assert layout.foot_load(1) == layout.slices["contact_foot1"].start + 3
    assert layout.point_height("toe", 2) == layout.slices["pos_toe2"].start + 2


def test_sensor_columns_are_a_view_where_adjacent_and_gathered_elsewhere():
    sd = np.arange(40.0).reshape(4, 10)
    adjacent = np.array([[2, 3, 4], [5, 6, 7]])
    view = sensor_columns(sd, adjacent)
    assert view.shape == (4, 2, 3) and np.shares_memory(view, sd)
    apart = np.array([[2, 3, 4], [8, 9, 0]])
    gathered = sensor_columns(sd, apart)
    assert not np.shares_memory(gathered, sd)
    for index, got in ((adjacent, view), (apart, gathered)):
        for i in range(4):  # row by row, element by element
            for j in range(2):
                for k in range(3):
                    assert got[i, j, k] == 10 * i + index[j, k]
