// The Residents card: the list with Edit / Remove, and the form that admits (POST /residents) or edits
// (PUT /residents/{id}) a resident with everything the API takes; the API's 422 is shown next to the field.

import { api, request } from './api.js';
import {
  checkedValues, clearErrors, clearOnEdit, el, fieldError, fillCheckList, listRow, numberOf, placeName, submitForm, t,
} from './formkit.js';

const $ = (id) => document.getElementById(id);
const CONTACT = ['name', 'relation', 'phone', 'email'];
const PHOTO_SIDE = 256; // [px] a contact's photo is scaled to fit this square before it is sent (a JPEG of ~20 kB)

/** ``file`` (any image the browser reads) as a JPEG Blob at most PHOTO_SIDE on each side. */
async function scaledPhoto(file) {
  const bitmap = await createImageBitmap(file);
  const scale = Math.min(1, PHOTO_SIDE / Math.max(bitmap.width, bitmap.height));
  const canvas = document.createElement('canvas');
  canvas.width = Math.round(bitmap.width * scale);
  canvas.height = Math.round(bitmap.height * scale);
  canvas.getContext('2d').drawImage(bitmap, 0, 0, canvas.width, canvas.height);
  return new Promise((resolve) => { canvas.toBlob(resolve, 'image/jpeg', 0.85); });
}

export class ResidentForm {
  /** @param {object} o onSaved() after a save or removal (the reminders card reloads its residents) */
  constructor({ onSaved }) {
    this.onSaved = onSaved;
    this.form = $('resident-form');
    clearOnEdit(this.form);
    this.residents = [];
    this.locations = {};
    this.editing = null; // the id being edited, or null for a new resident
    $('resident-add').addEventListener('click', () => this.open(null));
    $('resident-cancel').addEventListener('click', () => this.close());
    $('rf-contact-add').addEventListener('click', () => this.addContact({}));
    this.form.addEventListener('submit', (e) => {
      e.preventDefault();
      this.save();
    });
  }

  setResidents(residents) {
    this.residents = residents;
    const rows = residents.map((r) => this.row(r));
    $('resident-rows').replaceChildren(...rows);
    $('residents-state').textContent = residents.length ? '' : t('residents.none');
  }

  row(r) {
    return listRow(r.id, r.name, t('residents.roomOf', { room: r.room }), [
      [t('form.edit'), `${t('form.edit')} ${r.name}`, () => this.open(r)],
      [t('form.remove'), `${t('form.remove')} ${r.name}`, () => this.remove(r), { cls: 'small quiet', twoStep: true }],
    ]);
  }

  setLocations(locations) {
    this.locations = locations || {};
    if (!this.form.hidden) this.fillPlaces($('rf-room').value, this.checkedPlaces());
  }

  fillPlaces(room, places) {
    const names = Object.keys(this.locations).sort((a, b) => a.localeCompare(b));
    const options = [new Option(t('residents.chooseRoom'), ''), ...names.map((n) => new Option(n, n))];
    if (room && !names.includes(room)) options.push(new Option(room, room)); // a room deleted since: keep it visible
    $('rf-room').replaceChildren(...options);
    $('rf-room').value = room || '';
    fillCheckList($('rf-places'), names, places, t('residents.noPlaces'), (n) => placeName(n, this.locations[n]));
    $('residents-state').textContent = names.length ? '' : t('residents.noPlaces');
  }

  checkedPlaces() {
    return checkedValues($('rf-places'));
  }

  open(r) {
    this.editing = r ? r.id : null;
    clearErrors(this.form);
    $('resident-form-title').textContent = r ? t('residents.edit', { name: r.name }) : t('residents.new');
    const v = r || { name: '', form_of_address: '', room: '', usual_places: [], person_id: null, language: 'de',
      timezone: 'Europe/Berlin',
      preferred_distance: null, mode: 'auto', tablet_preset: 'auto', notes: '', contacts: [] };
    $('rf-name').value = v.name;
    $('rf-address').value = v.form_of_address || '';
    $('rf-id').value = r ? r.id : '';
    $('rf-id').disabled = Boolean(r);
    $('rf-person').value = v.person_id || '';
    $('rf-language').value = v.language;
    if ($('rf-language').value !== v.language) $('rf-language').append(new Option(v.language, v.language, true, true));
    $('rf-timezone').value = v.timezone;
    $('rf-distance').value = v.preferred_distance ?? '';
    $('rf-mode').value = v.mode;
    $('rf-preset').value = v.tablet_preset;
    $('rf-notes').value = v.notes;
    $('rf-contacts').replaceChildren();
    for (const c of v.contacts) this.addContact(c);
    this.fillPlaces(v.room, v.usual_places);
    this.form.hidden = false;
    $('rf-name').focus();
  }

  close() {
    this.form.hidden = true;
    this.editing = null;
  }

  addContact(c) {
    const li = el('li', { class: 'contact' });
    for (const key of CONTACT) {
      const input = el('input', { type: key === 'email' ? 'email' : 'text', 'data-key': key, spellcheck: 'false' });
      input.value = c[key] || '';
      const label = el('label');
      label.append(el('span', { class: 'muted' }, t(`contact.${key}`)), input);
      li.append(label);
    }
    li.dataset.photo = c.photo || '';
    li.append(this.photoField(li, c));
    const remove = el('button', { type: 'button', class: 'small quiet' }, t('contact.remove'));
    remove.addEventListener('click', () => {
      li.remove();
      this.numberContacts();
    });
    li.append(remove);
    $('rf-contacts').append(li);
    this.numberContacts();
  }

  /** A contact's photo (shown on the tablet when they call): a preview, "Choose a photo…", "No photo". */
  photoField(li, c) {
    const preview = el('img', { class: 'contact-photo', alt: '' });
    preview.hidden = true;
    if (c.photo && this.editing) {
      request('GET', `/residents/${encodeURIComponent(this.editing)}/photos/${c.photo}`, undefined, { as: 'blob' })
        .then((blob) => { preview.src = URL.createObjectURL(blob); preview.hidden = false; }).catch(() => {});
    }
    const input = el('input', { type: 'file', accept: 'image/jpeg,image/png,image/webp', 'data-key': 'photo' });
    input.addEventListener('change', async () => {
      const file = input.files[0];
      if (!file) return;
      try {
        li.pendingPhoto = await scaledPhoto(file);
        preview.src = URL.createObjectURL(li.pendingPhoto);
        preview.hidden = false;
      } catch {
        fieldError(this.form, input.dataset.field, t('contact.photoBad'));
      }
    });
    const clear = el('button', { type: 'button', class: 'small quiet' }, t('contact.photoNone'));
    clear.addEventListener('click', () => {
      li.dataset.photo = '';
      li.pendingPhoto = null;
      input.value = '';
      preview.hidden = true;
    });
    const label = el('label');
    label.append(el('span', { class: 'muted' }, t('contact.photo')), input);
    const box = el('div', { class: 'contact-photo-field' });
    box.append(preview, label, clear);
    return box;
  }

  /** Each contact's inputs carry data-field "contacts.<i>.<key>", as the API names them in a 422. */
  numberContacts() {
    [...$('rf-contacts').children].forEach((li, i) => {
      for (const input of li.querySelectorAll('input')) input.dataset.field = `contacts.${i}.${input.dataset.key}`;
    });
  }

  body() {
    const distance = numberOf($('rf-distance'));
    if (Number.isNaN(distance)) return { local: ['preferred_distance', t('error.number')] };
    const contacts = [...$('rf-contacts').children].map((li) => ({
      ...Object.fromEntries([...li.querySelectorAll('input:not([type=file])')]
        .map((input) => [input.dataset.key, input.value.trim()])),
      photo: li.dataset.photo || null,
    }));
    const body = {
      name: $('rf-name').value.trim(),
      form_of_address: $('rf-address').value.trim(),
      room: $('rf-room').value,
      usual_places: this.checkedPlaces(),
      person_id: $('rf-person').value.trim() || null,
      language: $('rf-language').value,
      timezone: $('rf-timezone').value.trim(),
      preferred_distance: distance,
      mode: $('rf-mode').value,
      tablet_preset: $('rf-preset').value,
      contacts,
      notes: $('rf-notes').value,
    };
    const id = $('rf-id').value.trim();
    if (!this.editing && id) body.id = id;
    return { body };
  }

  async save() {
    const saved = await submitForm(this.form, () => this.body(), async (body) => {
      const made = this.editing ? await api.putResident(this.editing, body) : await api.createResident(body);
      return this.savePhotos(made, body);
    });
    if (!saved) return;
    this.close();
    $('residents-state').textContent = t('residents.saved', { name: saved.name });
    this.onSaved(saved);
  }

  /** Upload the photos chosen in this form (the resident exists now), then store the contacts naming them. */
  async savePhotos(saved, body) {
    const rows = [...$('rf-contacts').children];
    if (!rows.some((li) => li.pendingPhoto)) return saved;
    this.editing = saved.id;
    for (const [i, li] of rows.entries()) {
      if (!li.pendingPhoto) continue;
      try {
        const up = await request('POST', `/residents/${encodeURIComponent(saved.id)}/photos`, li.pendingPhoto,
          { type: 'image/jpeg' });
        li.dataset.photo = up.photo;
        li.pendingPhoto = null;
        body.contacts[i].photo = up.photo;
      } catch (err) {
        err.details = [{ field: `contacts.${i}.photo`, message: err.message }];
        throw err;
      }
    }
    const { id, ...rest } = body;
    return api.putResident(saved.id, rest);
  }

  async remove(r) {
    try {
      await api.deleteResident(r.id);
      if (this.editing === r.id) this.close();
      $('residents-state').textContent = t('residents.removed', { name: r.name });
      this.onSaved(null);
    } catch (err) {
      $('residents-state').textContent = t('form.failed', { message: err.message });
    }
  }
}
