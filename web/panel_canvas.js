// Shared by the small canvas panels (minimap, plot): match the canvas to its CSS size at the
// device pixel ratio (capped at 2), and clear it to the panel background. Returns the size in
// CSS pixels, or null while the panel is hidden (compact mode).
export function beginPanel(canvas, ctx) {
  const dpr = Math.min(window.devicePixelRatio || 1, 2);
  const w = canvas.clientWidth;
  const h = canvas.clientHeight;
  if (w === 0 || h === 0) return null;
  if (canvas.width !== Math.round(w * dpr)) canvas.width = Math.round(w * dpr);
  if (canvas.height !== Math.round(h * dpr)) canvas.height = Math.round(h * dpr);
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  ctx.fillStyle = 'rgba(4, 20, 28, 0.72)';
  ctx.fillRect(0, 0, w, h);
  return { w, h };
}
