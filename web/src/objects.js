// Scene objects, drawn as the sphere sets the collision code uses (so what touches is what is shown). An object
// turns amber while a hand touches it and green while it is held.
import * as THREE from 'three';
import { positionFromEnu, quaternionFromEnu } from './frames.js';
import { ObjectFlags } from './protocol.js';

const COLOURS = {
  grabbable: new THREE.Color('#5b8def'),
  fixed: new THREE.Color('#8a94a6'),
  touched: new THREE.Color('#f2c14e'),
  held: new THREE.Color('#2fd18b'),
};

/** More spheres than this in one object: each is drawn coarse. */
const MANY_SPHERES = 24;

export class SceneObjects {
  constructor(scene) {
    this.group = new THREE.Group();
    this.group.name = 'objects';
    this.objects = [];
    // An object of many small spheres (a table, a cup: hundreds) gets a coarse sphere: the fine one would cost
    // hundreds of thousands of triangles per frame, twice with shadows, for no difference one can see.
    this.unitSphere = new THREE.SphereGeometry(1, 20, 14);
    this.coarseSphere = new THREE.IcosahedronGeometry(1, 1);
    const matrix = new THREE.Matrix4();
    for (const obj of scene?.objects ?? []) {
      const material = new THREE.MeshStandardMaterial({
        color: obj.grabbable ? COLOURS.grabbable : COLOURS.fixed,
        roughness: 0.35,
        metalness: 0.1,
      });
      const spheres = obj.spheres ?? [];
      const geometry = spheres.length > MANY_SPHERES ? this.coarseSphere : this.unitSphere;
      const mesh = new THREE.InstancedMesh(geometry, material, Math.max(spheres.length, 1));
      spheres.forEach(([x, y, z, r], k) => {
        matrix.makeScale(r, r, r).setPosition(x, y, z);
        mesh.setMatrixAt(k, matrix);
      });
      mesh.count = spheres.length;
      mesh.castShadow = true;
      mesh.frustumCulled = false;
      const holder = new THREE.Group();
      holder.name = obj.id;
      holder.visible = false;
      holder.add(mesh);
      this.group.add(holder);
      this.objects.push({ info: obj, holder, material, state: '' });
    }
  }

  update(snapshot) {
    const count = Math.min(this.objects.length, snapshot.objects.length);
    for (let i = 0; i < count; i++) {
      const o = this.objects[i];
      const s = snapshot.objects[i];
      o.holder.visible = true;
      positionFromEnu(s.position, o.holder.position);
      quaternionFromEnu(s.q, o.holder.quaternion);
      const held = (s.flags & (ObjectFlags.heldLeft | ObjectFlags.heldRight)) !== 0;
      const touched = (s.flags & ObjectFlags.touched) !== 0;
      const state = held ? 'held' : touched ? 'touched' : o.info.grabbable ? 'grabbable' : 'fixed';
      if (state !== o.state) {
        o.state = state;
        o.material.color.copy(COLOURS[state]);
        o.material.emissive.copy(state === 'held' || state === 'touched' ? COLOURS[state] : new THREE.Color(0, 0, 0));
        o.material.emissiveIntensity = state === 'held' || state === 'touched' ? 0.35 : 0;
      }
    }
  }

  dispose() {
    this.unitSphere.dispose();
    this.coarseSphere.dispose();
    for (const o of this.objects) o.material.dispose();
  }
}
