"""The figure of a planar finger's theta1 slices."""


from core_fixtures import robotiq
from grasp_state_monitor.core.plane.slices import planar_plane
from grasp_state_monitor.viz.planar_plot import plot_planar_slices
from PIL import Image


def test_slices_are_drawn_side_by_side(tmp_path):
    finger = robotiq()
    planes = [planar_plane(finger, t, torque=0.5, k2_steps=20, theta2_steps=20)
              for t in (0.0, 0.5)]
    path = plot_planar_slices(planes, tmp_path / 'slices.png', title='2F-85')
    with Image.open(path) as image:
        width, height = image.size
        colours = {c for _, c in image.convert('RGB').getcolors(1 << 20)}
    assert (width, height) == (1100, 460)
    assert (235, 235, 235) in colours            # the states a slice cannot reach
    assert (49, 130, 189) in colours             # the transmission stop's region
