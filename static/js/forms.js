// The operator's forms on the dashboard: residents and reminders (cards shown to operators only), started when
// the dashboard signs in (body loses "logged-out"); the residents are loaded at sign-in and after every reconnect,
// then kept current by the pushes of the WebSocket topic "residents" (no polling), the rooms by the named
// locations the page loads (event "mobika:locations" from main.js).

import { api } from './api.js';
import { translate } from './formkit.js';
import { mountGuestCard } from './guestcard.js';
import { GuestForm } from './guestform.js';
import { ReminderForm } from './reminderform.js';
import { ResidentForm } from './residentform.js';
import { follow as followTopic } from './stream.js';

const $ = (id) => document.getElementById(id);
const CARDS = ['residents-card', 'reminders-card', 'guests-card'];

class Forms {
  constructor() {
    mountGuestCard($('guests-card'));
    translate();
    this.running = false;
    this.unfollow = null;
    this.list = [];
    this.reminders = new ReminderForm();
    this.residents = new ResidentForm({ onSaved: () => this.loadResidents() });
    this.guests = new GuestForm();
    document.addEventListener('mobika:locations', (e) => {
      this.residents.setLocations(e.detail);
      this.guests.setLocations(e.detail);
    });
  }

  async start() {
    if (this.running) return;
    this.running = true;
    let role = null;
    try {
      ({ role } = await api.whoami());
    } catch {
      role = null;
    }
    if (!this.running || role !== 'operator') return;
    for (const id of CARDS) $(id).hidden = false;
    this.unfollow = followTopic('residents', (d) => this.onResident(d), () => this.loadResidents());
    this.loadResidents();
  }

  stop() {
    this.running = false;
    if (this.unfollow) this.unfollow();
    this.unfollow = null;
    for (const id of CARDS) $(id).hidden = true;
    this.residents.close();
    this.reminders.close();
    this.guests.close();
  }

  onResident(data) {
    const id = data.event === 'deleted' ? data.id : data.resident.id;
    const others = this.list.filter((r) => r.id !== id);
    this.show(data.event === 'deleted' ? others : [...others, data.resident]);
  }

  show(list) {
    this.list = list.sort((a, b) => a.name.localeCompare(b.name));
    this.residents.setResidents(this.list);
    this.reminders.setResidents(this.list);
    this.guests.setResidents(this.list);
  }

  async loadResidents() {
    try {
      const list = await api.residents();
      if (this.running) this.show(list);
    } catch (err) {
      $('residents-state').textContent = err.message;
    }
  }
}

const forms = new Forms();
const follow = () => (document.body.classList.contains('logged-out') ? forms.stop() : forms.start());
new MutationObserver(follow).observe(document.body, { attributes: true, attributeFilter: ['class'] });
follow();
