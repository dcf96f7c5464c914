// A web worker for the app's region-of-attraction maps: it loads the dynamics core's own
// WebAssembly module (`lagrange_lab_core`, built for speed: the page's module is built for
// size, where the compiler does not vectorize the batched lanes) and runs batches of cells with
// the same code as the page and the CLI, so a map computes beside the frames, to the same bits.
// Where that module cannot load, it runs the page's own module (sent by the page, compiled).
//
// The page sends a map's batches all at once; they wait here, in order, and between two
// batches the worker reads its messages, so a batch the page no longer wants (its map started
// afresh) is dropped before it runs.
let ready = null;
let glue = null;
const queue = [];
let pumping = false;

// A turn of the event loop through a message to ourselves, not `setTimeout(0)`: browsers hold
// a timeout nested more than a few deep back by 4 ms (measured in Chromium: 100 yields took
// 412 ms by timeouts, 6 ms by messages), which was as long as a batch of cells takes.
const channel = new MessageChannel();
let resume = null;
channel.port1.onmessage = () => resume?.();
function yieldToMessages() {
  return new Promise((resolve) => {
    resume = resolve;
    channel.port2.postMessage(null);
  });
}

async function pump() {
  pumping = true;
  await ready;
  while (queue.length > 0) {
    const batch = queue.shift();
    try {
      const result = glue.lagrange_lab_map_cells(batch.job, batch.cells);
      self.postMessage({ ticket: batch.ticket, result }, [result.buffer]);
    } catch (e) {
      self.postMessage({ ticket: batch.ticket, error: String(e?.message ?? e) });
    }
    // Let the messages that came meanwhile in (a forget, more batches).
    await yieldToMessages();
  }
  pumping = false;
}

async function load(message) {
  try {
    glue = await import('./lagrange_lab_core.js');
    await glue.default();
  } catch (e) {
    console.warn(`map worker: the core module did not load (${e?.message ?? e}); using the page's`);
    glue = await import(`./${message.name}.js`);
    await glue.default({ module_or_path: message.module });
  }
  // A small map first, so that the page's first map runs on fully compiled code (see
  // `lagrange_lab_warm_up`).
  try {
    glue.lagrange_lab_warm_up();
  } catch {
    // Only a warm-up.
  }
}

self.onmessage = (event) => {
  const message = event.data;
  if (message.init) {
    ready = load(message);
    return;
  }
  if (message.forget !== undefined) {
    const at = queue.findIndex((b) => b.ticket === message.forget);
    if (at >= 0) {
      queue.splice(at, 1);
      // So the page stops waiting for it.
      self.postMessage({ ticket: message.forget, dropped: true });
    }
    return;
  }
  queue.push(message);
  if (!pumping) pump();
};
