// The API token field of the launch form: a server started with --token wants its token on
// POST and DELETE (and with --reads token on the GETs of runs), so the field is shown after a 401.

import { getToken, setToken } from './api.js';
import { $ } from './util.js';

export function showTokenField() {
  const wrap = $('#token-wrap');
  wrap.hidden = false;
  $('#api-token').value = getToken();
  $('#api-token').focus();
}

/** Keeps the token entered (api.js sends it on every request), then calls `onTokenChange()`. */
export function initTokenField(onTokenChange) {
  $('#api-token').addEventListener('change', (event) => {
    setToken(event.target.value.trim());
    onTokenChange();
  });
  if (getToken()) $('#token-wrap').hidden = false;
}
