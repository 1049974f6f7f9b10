"""Interactive views for notebooks (ipywidgets): move the joints, watch both cameras.

Display only. ipywidgets is imported here, never by ``import ivrkit``.
"""

import cv2
import ipywidgets
import numpy as np

from ivrkit import geometry


def _png(image):
    """Encode an ``(H, W, 3) uint8`` RGB image as PNG bytes."""
    ok, data = cv2.imencode(".png", np.ascontiguousarray(image[..., ::-1]))
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 image
        raise RuntimeError("PNG encoding failed")
    return data.tobytes()


def joint_viewer(sim, *, q=(0.0, 0.0, 0.0, 0.0), width=360):
    """Four joint sliders and both camera images, updating live as a slider moves.

    Moving a slider places the joints at once (``sim.set_joints``) and re-renders both cameras.

    Parameters
    ----------
    sim : ivrkit.Sim
        The world to move; the viewer keeps using it, so keep it open while you use the viewer.
    q : (4,) float, radians
        Starting joint angles.
    width : int, pixels
        Displayed width of each camera image.

    Returns
    -------
    viewer : ipywidgets.VBox
        Its ``sliders`` attribute holds the four FloatSliders ``q1``..``q4`` and its ``images``
        attribute the two ``ipywidgets.Image`` widgets.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=64) as sim:
    ...     viewer = joint_viewer(sim)
    ...     before = viewer.images[0].value
    ...     viewer.sliders[1].value = 1.0
    ...     after = viewer.images[0].value
    >>> before != after
    True
    """
    sliders = [
        ipywidgets.FloatSlider(value=float(angle), min=float(low), max=float(high), step=0.01,
                               description=f"q{i + 1}", continuous_update=True,
                               readout_format=".2f", layout=ipywidgets.Layout(width="420px"))
        for i, (angle, (low, high)) in enumerate(zip(q, geometry.JOINT_LIMITS))
    ]
    images = [ipywidgets.Image(format="png", layout=ipywidgets.Layout(width=f"{width}px"))
              for _ in range(2)]
    captions = [ipywidgets.HTML(f"<b>camera {k + 1}</b> ({plane} plane)")
                for k, plane in enumerate(("yz", "xz"))]

    def update(_change=None):
        sim.set_joints([s.value for s in sliders])
        for widget, image in zip(images, sim.render()):
            widget.value = _png(image)

    for slider in sliders:
        slider.observe(update, names="value")
    update()
    cameras = ipywidgets.HBox([ipywidgets.VBox([c, i]) for c, i in zip(captions, images)])
    viewer = ipywidgets.VBox([ipywidgets.VBox(sliders), cameras])
    viewer.sliders, viewer.images = sliders, images
    return viewer
