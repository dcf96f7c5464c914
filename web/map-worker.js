// A web worker for the app's region-of-attraction maps: it loads the WebAssembly module the
// page runs (sent by the page, already compiled) and runs batches of cells with the same code,
// so a map computes beside the frames, to the same bits.
//
// The page sends a map's batches all at once; they wait here, in order, and between two
// batches the worker reads its messages, so a batch the page no longer wants (its map started
// afresh) is dropped before it runs.
let ready = null;
let glue = null;
const queue = [];
let pumping = false;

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
    await new Promise((resolve) => setTimeout(resolve, 0));
  }
  pumping = false;
}

self.onmessage = (event) => {
  const message = event.data;
  if (message.init) {
    ready = (async () => {
      glue = await import(`./${message.name}.js`);
      await glue.default({ module_or_path: message.module });
    })();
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
