// The settings panel as a StreamConfig (proto3 JSON naming); only what the user set is sent, so
// the server's defaults apply to the rest.
const $ = (id) => document.getElementById(id);

function number(id) {
  const v = $(id).value.trim();
  if (v === '') return undefined;
  const n = Number(v);
  if (!Number.isFinite(n)) throw new Error(`${$(id).closest('label')?.textContent.trim() ?? id}: ${JSON.stringify(v)} is not a number`);
  return n;
}

/** The config fields the settings give (database, seed, controls, latency). */
export function settingsConfig() {
  const config = { database: $('database').value, seed: String(Math.max(0, Math.trunc(number('seed') ?? 0))) };
  const ablation = {};
  for (const [id, key] of [['no-audio', 'noAudio'], ['no-text', 'noText'], ['no-phase', 'noPhase'], ['audio-cosine', 'audioCosine'], ['mismatched', 'mismatched']]) {
    if ($(id).checked) ablation[key] = true;
  }
  const controls = {};
  for (const [id, key] of [['pose-weight', 'poseWeight'], ['audio-weight', 'audioWeight'], ['text-weight', 'textWeight'], ['frequency-weight', 'frequencyWeight']]) {
    const v = number(id);
    if (v !== undefined) controls[key] = v;
  }
  const rank = number('candidate-rank');
  if (rank) controls.candidateRank = Math.trunc(rank);
  if ($('first-code-most-frequent').checked) controls.firstCodeMostFrequent = true;
  if (Object.keys(ablation).length) controls.ablation = ablation;
  if (Object.keys(controls).length) config.controls = controls;
  const latency = {};
  const wait = number('word-wait');
  if (wait !== undefined) latency.wordWaitMs = Math.trunc(wait);
  const lookahead = number('lookahead');
  if (lookahead !== undefined) latency.lookaheadCodes = Math.trunc(lookahead);
  if (Object.keys(latency).length) config.latency = latency;
  return config;
}

/** Seconds added to the algorithmic latency before a recording plays. */
export const playbackMargin = () => (number('margin') ?? 250) / 1000;

/** Fills the database menu from GET /v1/info. */
export function showDatabases(info) {
  const select = $('database');
  select.replaceChildren(...info.databases.map((d) => {
    const option = document.createElement('option');
    option.value = d.name;
    option.textContent = `${d.name} (${(d.seconds / 60).toFixed(1)} min)`;
    option.selected = d.isDefault;
    return option;
  }));
  $('audio-cosine').disabled = !info.databases.find((d) => d.isDefault)?.audioFeatures;
  select.onchange = () => {
    const d = info.databases.find((x) => x.name === select.value);
    $('audio-cosine').disabled = !d?.audioFeatures;
    if ($('audio-cosine').disabled) $('audio-cosine').checked = false;
  };
}
