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

// ---- the API key -----------------------------------------------------------------------------
// Only in this tab's sessionStorage (gone when the tab closes), never in a URL, a log or a
// message: the client sends it to this server alone (docs/SECURITY.md).
const KEY_STORAGE = 'qpgesture.apiKey';

/** The key in the field (spaces around a pasted key dropped), or null for none. */
export function apiKey() {
  const key = $('api-key').value.trim();
  return key === '' ? null : key;
}

/** Fills the field from this tab's storage, keeps it there as it is typed, and calls `changed`
 * once an edit is done (Enter or leaving the field). */
export function keepApiKey(changed) {
  const field = $('api-key');
  try {
    field.value = sessionStorage.getItem(KEY_STORAGE) ?? '';
  } catch {
    // Storage turned off: the key lives in the field only.
  }
  field.addEventListener('input', () => {
    try {
      if (field.value.trim()) sessionStorage.setItem(KEY_STORAGE, field.value.trim());
      else sessionStorage.removeItem(KEY_STORAGE);
    } catch {
      // As above.
    }
  });
  field.addEventListener('change', () => changed(apiKey()));
}

/** Marks the key field as what to fix (or not), opening the settings and focusing it. */
export function markApiKey(needed) {
  $('api-key-label').classList.toggle('needed', needed);
  if (!needed) return;
  $('settings').open = true;
  $('api-key').focus();
}
