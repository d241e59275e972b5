// One side of a call: an RTCPeerConnection with perfect negotiation (either side may renegotiate; the polite one,
// the kiosk, gives way on an offer collision), the signalling over the daemon's WebSocket, and getStats figures.

export class CallPeer {
  constructor({ signal, polite, iceServers, media, onTrack, onState, onChannel }) {
    this.signal = signal; // (kind, payload) => sends {op: 'call', kind, call, ...payload}
    this.polite = polite;
    this.makingOffer = false;
    this.ignoreOffer = false;
    this.queue = Promise.resolve(); // signalling messages are handled one after the other
    this.pc = new RTCPeerConnection({ iceServers });
    for (const track of media.getTracks()) this.pc.addTrack(track, media);
    for (const kind of ['audio', 'video']) { // a side without a camera or microphone still receives them
      if (!media.getTracks().some((tr) => tr.kind === kind)) this.pc.addTransceiver(kind, { direction: 'recvonly' });
    }
    this.pc.ontrack = ({ track, streams }) => onTrack(streams[0] || new MediaStream([track]));
    this.pc.onicecandidate = ({ candidate }) => { if (candidate) this.signal('ice', { candidate }); };
    this.onState = onState;
    this.pc.onconnectionstatechange = () => onState(this.pc.connectionState);
    this.pc.ondatachannel = ({ channel }) => onChannel(channel);
    this.pc.onnegotiationneeded = async () => {
      try {
        this.makingOffer = true;
        await this.pc.setLocalDescription();
        this.signal('offer', { description: this.pc.localDescription });
      } catch (err) {
        console.warn('negotiation', err);
      } finally {
        this.makingOffer = false;
      }
    };
  }

  // the caller's drive commands: unordered, never retransmitted (a late command is worse than none)
  driveChannel() {
    return this.pc.createDataChannel('drive', { ordered: false, maxRetransmits: 0 });
  }

  // the other party joined again (its socket dropped) or we did: what either sent meanwhile may be lost, so report
  // our state and offer again when ours is unanswered, else restart ICE (a fresh offer, new candidates); nothing
  // more once connected
  resync() {
    this.onState(this.pc.connectionState);
    if (this.pc.connectionState === 'connected') return;
    if (this.pc.signalingState === 'have-local-offer') this.signal('offer', { description: this.pc.localDescription });
    else this.pc.restartIce();
  }

  receive(msg) {
    this.queue = this.queue.then(() => this.handle(msg)).catch((err) => console.warn('signal', err));
    return this.queue;
  }

  async handle(msg) {
    if (msg.description) {
      const d = msg.description;
      const collision = d.type === 'offer' && (this.makingOffer || this.pc.signalingState !== 'stable');
      this.ignoreOffer = !this.polite && collision;
      if (this.ignoreOffer) return;
      await this.pc.setRemoteDescription(d);
      if (d.type === 'offer') {
        await this.pc.setLocalDescription();
        this.signal('answer', { description: this.pc.localDescription });
      }
    } else if (msg.candidate) {
      try {
        await this.pc.addIceCandidate(msg.candidate);
      } catch (err) {
        if (!this.ignoreOffer) throw err;
      }
    }
  }

  // what the connection is like: video frames decoded, frame rate, round trip, loss
  async stats() {
    const out = { framesDecoded: 0, fps: 0, rtt: null, lost: 0, received: 0 };
    const report = await this.pc.getStats();
    report.forEach((s) => {
      if (s.type === 'inbound-rtp' && s.kind === 'video') {
        out.framesDecoded = s.framesDecoded || 0;
        out.fps = s.framesPerSecond || 0;
      }
      if (s.type === 'inbound-rtp') {
        out.lost += s.packetsLost || 0;
        out.received += s.packetsReceived || 0;
      }
      if (s.type === 'candidate-pair' && s.nominated && s.currentRoundTripTime !== undefined) {
        out.rtt = s.currentRoundTripTime;
      }
    });
    return out;
  }

  close() {
    this.pc.close();
  }
}

// good / fair / poor from the figures: round trip and the share of packets lost
export function quality(s) {
  const loss = s.received ? s.lost / (s.lost + s.received) : 0;
  if ((s.rtt !== null && s.rtt > 0.4) || loss > 0.08) return 'poor';
  if ((s.rtt !== null && s.rtt > 0.15) || loss > 0.02 || s.fps < 10) return 'fair';
  return 'good';
}
