// The Guest links card's markup, one copy for every page that has the card (the dashboard, the ward view):
// mountGuestCard() fills an empty <section id="guests-card"> with it in the page's language; guestform.js runs it.

import { translate } from './formkit.js';

const MARKUP = `
  <div class="card-head">
    <h2 id="guests-title" data-i18n="guests.title">Guest links (video calls)</h2>
    <label class="inline"><span data-i18n="guests.for">For</span>
      <select id="guest-resident" data-field="resident_id"></select></label>
    <button id="guest-add" type="button" class="primary" data-i18n="guests.add">Make a guest link</button>
  </div>
  <ul id="guest-rows" class="form-rows" aria-label="Guest links of the chosen resident"
      data-i18n-label="guests.rowsLabel"></ul>
  <form id="guest-form" class="edit-form" novalidate hidden>
    <h3 data-i18n="guests.new">New guest link</h3>
    <div class="form-grid">
      <label data-i18n="guests.contact" for="gf-contact">Who calls</label>
      <select id="gf-contact" data-field="contact"></select>
      <label data-i18n="guests.name" for="gf-name">Name on the tablet</label>
      <input id="gf-name" type="text" data-field="name" maxlength="100" spellcheck="false">
      <label data-i18n="guests.when" for="gf-when">When</label>
      <select id="gf-when">
        <option value="once" data-i18n="guests.once">Once, within a window (up to 24 h)</option>
        <option value="hours" data-i18n="guests.hours">Recurring visiting hours</option>
      </select>
      <label data-i18n="guests.from" for="gf-from" data-when="once">Valid from</label>
      <input id="gf-from" type="datetime-local" data-field="valid_from" data-when="once">
      <label data-i18n="guests.forHours" for="gf-for" data-when="once">Valid for [h]</label>
      <input id="gf-for" type="number" data-field="valid_for" min="1" max="24" step="1" value="4"
             data-when="once">
      <label data-i18n="guests.repeat" for="gf-repeat" data-when="hours">Repeat</label>
      <select id="gf-repeat" data-field="hours.rrule" data-when="hours">
        <option value="daily" data-i18n="repeat.daily">Every day</option>
        <option value="weekdays" data-i18n="repeat.weekdays">Monday to Friday</option>
        <option value="weekly" data-i18n="repeat.weekly">Weekly on …</option>
      </select>
      <span class="form-label" data-i18n="reminders.days" data-when="hours" data-repeat="weekly">Days</span>
      <div id="gf-days" class="check-list days" role="group" aria-label="Days" data-i18n-label="guests.daysLabel"
           data-when="hours"
           data-repeat="weekly"></div>
      <label data-i18n="guests.firstDay" for="gf-date" data-when="hours">First day</label>
      <input id="gf-date" type="date" data-field="hours.start" data-when="hours">
      <label data-i18n="guests.visitFrom" for="gf-start" data-when="hours">From (the resident's time)</label>
      <input id="gf-start" type="time" value="15:00" data-field="hours.duration" data-when="hours">
      <label data-i18n="guests.visitTo" for="gf-end" data-when="hours">Until</label>
      <input id="gf-end" type="time" value="17:00" data-when="hours">
      <label data-i18n="guests.days" for="gf-weeks" data-when="hours">For how many days</label>
      <input id="gf-weeks" type="number" data-field="valid_for" min="1" max="90" step="1" value="28"
             data-when="hours">
      <label data-i18n="guests.length" for="gf-length">Each call at most [min]</label>
      <input id="gf-length" type="number" data-field="call_length" min="1" max="120" step="1" value="30">
      <span class="form-label" data-i18n="guests.uses">Calls</span>
      <label class="toggle"><input id="gf-single" type="checkbox" data-field="single_use">
        <span data-i18n="guests.single">Only one call</span></label>
      <label data-i18n="guests.pin" for="gf-pin">PIN (optional, 4–8 digits)</label>
      <input id="gf-pin" type="text" inputmode="numeric" autocomplete="off" maxlength="8" data-field="pin"
             spellcheck="false">
      <span class="form-label" data-i18n="guests.may">The guest may</span>
      <div class="check-list" role="group" aria-label="Permissions" data-i18n-label="guests.may"
           data-field="permissions">
        <label class="toggle"><input id="gf-drive" type="checkbox" data-field="permissions.drive">
          <span data-i18n="guests.drive">drive the robot (slowly)</span></label>
        <label class="toggle"><input id="gf-height" type="checkbox" data-field="permissions.tablet_height">
          <span data-i18n="guests.height">move the tablet up and down</span></label>
      </div>
      <span class="form-label" data-i18n="guests.places">Send the robot to</span>
      <div id="gf-places" class="check-list" role="group" aria-label="Places the guest may send the robot to"
           data-i18n-label="guests.placesLabel"
           data-field="permissions.locations"></div>
      <label data-i18n="guests.notes" for="gf-notes">Notes (for a clinician's visit)</label>
      <textarea id="gf-notes" data-field="notes" rows="2" maxlength="2000"></textarea>
    </div>
    <output id="gf-summary" class="summary" for="gf-repeat gf-start gf-end"></output>
    <p class="form-error" data-error-for="" role="alert"></p>
    <div class="form-buttons">
      <button type="submit" class="primary" data-i18n="guests.make">Make the link</button>
      <button id="guest-cancel" type="button" class="quiet" data-i18n="form.cancel">Cancel</button>
    </div>
  </form>
  <div id="guest-made" class="guest-made" hidden>
    <h3 id="guest-made-title"></h3>
    <p data-i18n="guests.once_shown">Send this link to the guest now: it is shown only once.</p>
    <div class="guest-url">
      <label class="visually-hidden" for="guest-url" data-i18n="guests.link">Link</label>
      <input id="guest-url" type="text" readonly spellcheck="false">
      <button id="guest-copy" type="button" class="secondary" data-i18n="guests.copy">Copy</button>
    </div>
    <p id="guest-copied" class="hint" role="status" aria-live="polite"></p>
    <img id="guest-qr" class="guest-qr" alt="">
    <button id="guest-done" type="button" class="quiet" data-i18n="guests.done">Done</button>
  </div>
  <p id="guests-state" class="hint" role="status" aria-live="polite"></p>
`;

/** Fill ``section`` with the card (once) and translate it; returns the section. */
export function mountGuestCard(section) {
  if (!section.querySelector('#guest-form')) {
    section.innerHTML = MARKUP;
    translate(section);
  }
  return section;
}
