"""What each open page does for itself: a small script the page runs once, on load.

viser's page is a prebuilt client; two things a user sees there can only be set right in
the page itself, so the dashboard hands it this script (in an invisible image's ``onload``
of an HTML element, viser's way to carry markup):

* **A number box left empty shows the running value again.** viser's box sends nothing
  for an empty entry and redraws only when the value changes, so the server can neither
  tell that a box was emptied nor refill it. On leaving an empty box beside a slider, the
  script types the slider's value back into it (the thumb always shows the running value:
  :class:`dashboard.controls.NumberControl` reverts it); the box then sends that value
  like any typed one, and the server accepts it unchanged.
* **A browser that draws WebGL in software reopens the page at a lower pixel ratio.**
  Without a GPU (SwiftShader, llvmpipe, Microsoft's basic renderer), a 3D frame's cost
  is its pixel count, and two tabs at the screen's ratio draw about 8 frames/s on a
  2-core machine; at 0.5, about 15 (the README's "Frame rate and the drawing budget").
  So a page whose WebGL renderer names one of :data:`SOFTWARE_RENDERERS` reloads itself
  once with viser's ``fixedDpr`` query parameter at ``software_ratio``, unless its
  address already sets one (``--pixel-ratio``: the user's choice wins). With a GPU
  nothing changes.

``window.hhaPage`` says where the script is: ``"switching"`` while the page reloads at
the lower ratio, ``"settled"`` once it stays (tests and measurements wait for
:data:`SETTLED`).
"""

from __future__ import annotations

import html
import json

#: WebGL renderer names (``UNMASKED_RENDERER_WEBGL``) of software rasterizers.
SOFTWARE_RENDERERS = ("SwiftShader", "llvmpipe", "softpipe", "Software", "Basic Render")
#: A JavaScript predicate that is true once the page stays (for ``wait_for_function``).
SETTLED = "() => window.hhaPage === 'settled'"
#: A transparent 1x1 GIF: an image that loads, so that its ``onload`` runs.
_PIXEL = "data:image/gif;base64,R0lGODlhAQABAIAAAAAAAP///yH5BAEAAAAALAAAAAABAAEAAAIBRAA7"

_SCRIPT = """(() => {
  if (window.hhaPage) return;
  window.hhaPage = 'running';
  const thumbOf = (box) => { /* the thumb of the slider this box belongs to, or null */
    for (let n = box.parentElement, i = 0; n && i < 5; n = n.parentElement, i++) {
      const thumbs = n.querySelectorAll('[role="slider"]');
      if (thumbs.length === 0) continue;
      const boxes = n.querySelectorAll('input[type="text"]');
      return thumbs.length === 1 && boxes.length === 1 ? thumbs[0] : null;
    }
    return null;
  };
  document.addEventListener('focusout', (event) => {
    const box = event.target;
    if (!(box instanceof HTMLInputElement) || box.type !== 'text') return;
    if (box.value.trim() !== '') return;
    const thumb = thumbOf(box);
    const value = thumb && thumb.getAttribute('aria-valuenow');
    if (!value) return;
    Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set.call(box, value);
    box.dispatchEvent(new Event('input', { bubbles: true }));
  }, true);
  const ratio = RATIO;
  const url = new window.URL(window.location.href);  /* window's: a handler sees document.URL */
  if (ratio !== null && !url.searchParams.has('fixedDpr')) {
    let renderer = '';
    try {
      const gl = document.createElement('canvas').getContext('webgl');
      const info = gl && gl.getExtension('WEBGL_debug_renderer_info');
      const name = info ? info.UNMASKED_RENDERER_WEBGL : gl && gl.RENDERER;
      renderer = gl ? String(gl.getParameter(name)) : '';
    } catch (err) { renderer = ''; }
    if (NAMES.some((name) => renderer.includes(name))) {
      window.hhaPage = 'switching';
      url.searchParams.set('fixedDpr', String(ratio));
      window.location.replace(url.toString());
      return;
    }
  }
  window.hhaPage = 'settled';
})();"""


def page_script(software_ratio: float | None) -> str:
    """The script (JavaScript) with the pixel ratio a software-rendering browser switches
    to, canvas pixels per CSS pixel (None: it never switches)."""
    ratio = "null" if software_ratio is None else json.dumps(float(software_ratio))
    return _SCRIPT.replace("RATIO", ratio).replace("NAMES", json.dumps(SOFTWARE_RENDERERS))


def page_script_html(software_ratio: float | None) -> str:
    """The HTML element that runs :func:`page_script` once per page (an invisible image
    whose ``onload`` holds it)."""
    script = html.escape(page_script(software_ratio), quote=True)
    hidden = 'alt="" width="0" height="0" style="display:none"'
    return f'<img {hidden} src="{_PIXEL}" onload="{script}">'
