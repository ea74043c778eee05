// Embedding in Blue Robotics' Cockpit (its IFrame widget). Cockpit's widget answers a
// {type: 'cockpit:listenToDatalakeVariables', variable} message from the framed page by posting
// {type: 'cockpit:datalakeVariable', variable, value} into the frame each time the data-lake
// variable changes. The variable ids depend on the vehicle's setup, hence URL parameters.

export const inFrame = () => window.parent !== window;

// names: {depth: 'Depth', heading: 'Heading'} (our name -> Cockpit variable id).
// onValue(ourName, value): called for each update. Returns false when not in a frame.
export function listenToCockpit(names, onValue) {
  if (!inFrame()) return false;
  const byVariable = new Map(Object.entries(names).map(([ours, theirs]) => [theirs, ours]));
  window.addEventListener('message', (e) => {
    // Only the embedding page speaks for Cockpit; anything else posting here is ignored.
    if (e.source !== window.parent) return;
    const m = e.data;
    if (!m || typeof m !== 'object' || m.type !== 'cockpit:datalakeVariable') return;
    const ours = byVariable.get(m.variable);
    if (ours) onValue(ours, m.value);
  });
  // Cockpit's origin is the vehicle's address, unknown here: '*' (we send no secrets).
  for (const variable of byVariable.keys()) {
    window.parent.postMessage({ type: 'cockpit:listenToDatalakeVariables', variable }, '*');
  }
  return true;
}
