// Why the server said no, in the page's language: the API's stable reason (error.reason {code, params}) worded
// from the page's string table; an error without one is worded by its HTTP status. The server's message is the
// engineers' (English) and is never shown to the guest.

const BY_STATUS = { 401: 'reason_unknown', 403: 'reason_not_allowed', 409: 'reason_robot_cannot' };

/** The words for ``err`` (an Error with ``status`` and ``reason``); ``t(key, vars)`` the page's strings,
 * ``at(iso)`` a moment as the page shows it. */
export function reasonText(err, t, at) {
  const { code, params = {} } = err.reason || {};
  if (code === 'outside_hours') {
    return params.next ? t('reason_outside_hours', { time: at(params.next) }) : t('reason_no_visit_left');
  }
  if (code === 'not_yet') return t('reason_not_yet', { time: at(params.opens) });
  if (code && t.has(`reason_${code}`)) return t(`reason_${code}`, params);
  return t(BY_STATUS[err.status] || 'reason_failed', { status: err.status || '' });
}

/** The words for a finished call's end, from its last transition (who ended it), or null for the state's own. */
export function endText(call, t) {
  const last = call.transitions[call.transitions.length - 1] || {};
  if (last.by === 'emergency') return t('reason_ended_emergency');
  if (call.state === 'ended' && last.by === 'timeout') return t('reason_ended_length');
  return null;
}
