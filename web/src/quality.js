// How much the page asks of the graphics: a software renderer (SwiftShader, llvmpipe: a machine or a browser
// without a usable GPU) draws the shadowed, antialiased view at about one frame per second and keeps the CPU so
// busy that the page cannot take the snapshots as fast as they come. There the view is drawn without shadows and
// antialiasing, at one pixel per pixel. `?quality=full` or `?quality=low` in the page's address decides instead.

const SOFTWARE_RENDERERS = /swiftshader|llvmpipe|softpipe|software|microsoft basic render/i;

/** The unmasked name of the WebGL renderer ("" when the browser does not tell). */
export function rendererName() {
  const canvas = document.createElement('canvas');
  const gl = canvas.getContext('webgl2') ?? canvas.getContext('webgl');
  if (!gl) return '';
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const name = info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
  gl.getExtension('WEBGL_lose_context')?.loseContext();
  return String(name ?? '');
}

/** { low, renderer, reason }: low means no shadows, no antialiasing, pixel ratio 1. */
export function chooseQuality(search = location.search) {
  const renderer = rendererName();
  const asked = new URLSearchParams(search).get('quality');
  if (asked === 'full' || asked === 'low') return { low: asked === 'low', renderer, reason: `quality=${asked}` };
  const software = SOFTWARE_RENDERERS.test(renderer);
  return { low: software, renderer, reason: software ? 'software rendering' : '' };
}
