"""Writes the fuzz seeds of fuzz/seeds/{obj,ply,npy,manifest} and the small dataset (ds/) that
fuzz/make_seeds.sh trains the model and glTF seeds on. Run by fuzz/make_seeds.sh; see docs/fuzzing.md."""
import numpy as np, os, math
V=6
faces=[[0,1,2],[0,2,3],[1,4,5,2]]
def verts(p,e,t,T):
    ph=2*math.pi*t/(T-1)
    a=(1-math.cos(ph))/2
    out=[]
    for i in range(V):
        out.append([i*0.01*(1+0.1*p), (i%2)*0.01+0.003*a*(e+1)*(i+1), 0.002*a*p*(i%3)+0.001*e])
    return np.array(out,dtype=np.float32)
os.makedirs('ds',exist_ok=True)
T=9
for p in range(2):
    for e in range(2):
        d=f'ds/p{p}/e{e}'; os.makedirs(d,exist_ok=True)
        for t in range(T):
            with open(f'{d}/f_{t}.obj','w') as f:
                for v in verts(p,e,t,T): f.write('v %.6f %.6f %.6f\n'%tuple(v))
                for fc in faces: f.write('f '+' '.join(str(i+1) for i in fc)+'\n')
os.makedirs('seeds/obj',exist_ok=True); os.makedirs('seeds/ply',exist_ok=True); os.makedirs('seeds/npy',exist_ok=True); os.makedirs('seeds/manifest',exist_ok=True)
v=verts(1,1,3,T)
open('seeds/obj/quad.obj','w').write(open('ds/p1/e1/f_3.obj').read())
open('seeds/obj/rich.obj','w').write("# c\nmtllib a.mtl\no x\ng y\ns 1\nv 0 0 0 1\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 2 2\nv 3 3 3\nvt 0 0\nvn 0 0 1\nusemtl m\nf 1/1/1 2/1/1 3/1/1\nf -3//1 -2//1 -1//1\nf 1/1 2/1 5/1 6/1\n")
def ply(fmt, extra=False):
    hdr="ply\nformat %s 1.0\ncomment hi\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\n"%(fmt,V)
    if extra: hdr="ply\nformat %s 1.0\nobj_info x\nelement vertex %d\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty list uchar int extra\n"%(fmt,V)
    hdr+="element face %d\nproperty list uchar int vertex_indices\n"%len(faces)
    if extra: hdr+="element edge 1\nproperty int vertex1\nproperty int vertex2\n"
    hdr+="end_header\n"
    b=hdr.encode()
    if fmt=='ascii':
        s=''
        for x in v: s+='%g %g %g'%tuple(x)+(' 7 2 1 2' if extra else '')+'\n'
        for fc in faces: s+=str(len(fc))+' '+' '.join(map(str,fc))+'\n'
        if extra: s+='0 1\n'
        return b+s.encode()
    e='<' if 'little' in fmt else '>'
    for x in v:
        if extra: b+=np.array(x,dtype=e+'f8').tobytes()+bytes([7,2])+np.array([1,2],dtype=e+'i4').tobytes()
        else: b+=np.array(x,dtype=e+'f4').tobytes()
    for fc in faces: b+=bytes([len(fc)])+np.array(fc,dtype=e+'i4').tobytes()
    if extra: b+=np.array([0,1],dtype=e+'i4').tobytes()
    return b
for fmt in ['ascii','binary_little_endian','binary_big_endian']:
    open(f'seeds/ply/{fmt}.ply','wb').write(ply(fmt))
    open(f'seeds/ply/{fmt}_extra.ply','wb').write(ply(fmt,True))
seq=np.stack([verts(0,1,t,T) for t in range(T)])
np.save('seeds/npy/f32.npy',seq)
np.save('seeds/npy/f64_flat.npy',seq.reshape(T,3*V).astype(np.float64))
np.save('seeds/npy/f32_fortran_be.npy',np.asfortranarray(seq.astype('>f4')))
open('seeds/manifest/plain.toml','w').write('units = "m"\nfps = 30\n\n[person.p0]\nfps = 25\n')
open('seeds/manifest/seqs.toml','w').write('units = "cm"\nfps = 30\n\n[[sequence]]\nperson = "p0"\nexpression = "e0"\npath = "p0/e0"\n\n[[sequence]]\nperson = "p1"\nexpression = "e1"\npath = "p1/e1"\nfps = 24\n')
